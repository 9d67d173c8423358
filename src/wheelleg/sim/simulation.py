"""MuJoCo backend: the robot in its world, stepped at 1 kHz, seen through its sensors.

`Simulation` implements the robot interface (`wheelleg.interface.Robot`) and is the
only place that touches `mujoco.MjData`. Controllers get an `Observation` (the sensors
of `sim/sensors.py`: their noise, bias, resolution and latency) and give back a
`Command` that reaches the simulated motor drivers one bus latency later, for them to
turn into torques. The scenario's faults (`sim/faults.py`) act on both. Ground truth is
exposed for evaluation only.
"""

from __future__ import annotations

import mujoco
import numpy as np

from wheelleg.control.events import Event, EventList, EventSink
from wheelleg.control.types import Command, Observation
from wheelleg.interface import Robot, RobotStopped
from wheelleg.robot.joints import ACTUATED, N_ACTUATED
from wheelleg.robot.mjcf import IMU_ACCEL, IMU_GYRO, IMU_QUAT, robot_spec
from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.robot.rangefinders import with_housings
from wheelleg.robot.rotations import pitch_quat, quat_multiply, yaw_quat
from wheelleg.robot.tree import IMU_SITE, build_tree
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.drives import Drives
from wheelleg.sim.faults import FaultInjector, add_joint_locks
from wheelleg.sim.mujoco_truth import MujocoTruth
from wheelleg.sim.probes import KNEE_FORCE, TouchWatch
from wheelleg.sim.rangefinders import MujocoRays
from wheelleg.sim.sensing import RAW, RAW_SIZE, ScanModel, SensorModel
from wheelleg.sim.truth import Truth, true_params
from wheelleg.sim.truth_columns import BODY, FLOOR_HIT, KNEE, TUNNEL
from wheelleg.sim.world import build_world, tunnel_body_name


class Simulation(Robot):
    """The scenario's world with the (perturbed) robot in it. What happens to the
    simulated robot (injected faults starting and ending, unwanted contacts starting, a
    non-finite command dropped) goes to `events`."""

    def __init__(self, scenario: Scenario, seed: int | None = None,
                 nominal: RobotParams = DEFAULT, events: EventSink | None = None) -> None:
        self.scenario = scenario
        self.events = EventList() if events is None else events
        self.params = true_params(scenario, nominal)
        self.rng = np.random.default_rng(scenario.seed if seed is None else seed)
        self.rangefinder_mounts = scenario.sensors.mounts()
        tree = with_housings(build_tree(self.params), self.rangefinder_mounts)
        spec = robot_spec(self.params, tree)
        torso = spec.body("torso")
        torso.ipos = np.asarray(torso.ipos) + np.asarray(scenario.robot.perturbation.com_offset_m)
        build_world(spec, scenario.world)
        faults = scenario.disturbances.faults
        add_joint_locks(spec, faults)
        self.contact_groups = _add_contact_sensors(spec, tree, len(scenario.world.tunnels))
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.dt_s = m.opt.timestep
        self.drives = Drives(self.params, scenario.robot.perturbation.torque_limit_scale,
                             self.dt_s)
        # The drives model the limits; MuJoCo's own clamp must not undercut a stronger robot.
        m.actuator_ctrlrange *= max(1.0, scenario.robot.perturbation.torque_limit_scale)
        # Sensor layout.
        adr = {mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SENSOR, i): m.sensor_adr[i]
               for i in range(m.nsensor)}
        # MuJoCo's sensors are declared in the raw readings' order (`sim.sensing.RAW`),
        # so the first RAW_SIZE entries of `sensordata` are the raw reading vector.
        assert [adr[IMU_QUAT], adr[IMU_GYRO], adr[IMU_ACCEL], adr[f"{ACTUATED[0]}_pos"],
                adr[f"{ACTUATED[0]}_vel"], adr[f"{self.params.sides[0]}_ankle_force"],
                adr[f"{self.params.sides[-1]}_ankle_torque"] + 3] == [
            RAW[k].start for k in ("imu_quat", "imu_gyro", "imu_accel", "q", "dq", "ankle_ft")
        ] + [RAW_SIZE]
        self._q, self._dq = RAW["q"], RAW["dq"]
        self.sensor_slice = {"imu_quat": RAW["imu_quat"], "q": self._q, "dq": self._dq}
        """Slices of `MjData.sensordata`: true values, for evaluation and the drives' own
        encoders (the attitude is MuJoCo's frame quaternion, which no controller sees)."""
        self.contact_slices = {
            g: np.array([adr[n] for n in names], dtype=int)
            for g, names in self.contact_groups.items() if g != KNEE_FORCE
        }
        tunnels = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, tunnel_body_name(k))
                   for k in range(len(scenario.world.tunnels))}
        watched = np.concatenate((self.contact_slices[BODY], self.contact_slices[TUNNEL]))
        assert np.array_equal(watched, np.arange(watched.min(), watched.max() + 1))
        W = mujoco.mjtWarning
        self._unsound = self.data.warning.number[W.mjWARN_BADQPOS:W.mjWARN_BADQACC + 1]
        """MuJoCo's counts of non-finite or huge positions, velocities, accelerations:
        a live view of `MjData`, read every step."""
        self.touches = TouchWatch(
            m, slice(int(watched.min()), int(watched.max()) + 1),
            parts={mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, n.removeprefix("contact_"))
                   for n in self.contact_groups[BODY]},
            obstacles=set(np.flatnonzero(np.isin(m.geom_bodyid, list(tunnels))).tolist()))
        """Names each unwanted contact as it starts, in `events`."""
        # The pads push the floor down: the ground's vertical force is minus their z.
        self.knee_force_z = np.array([adr[n] + 2 for n in self.contact_groups[KNEE_FORCE]])
        self.sensors = SensorModel(scenario.sensors, self.rng, self.dt_s)
        # Joint addresses of the actuated joints (drives read their own encoders).
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in ACTUATED]
        self.qadr = m.jnt_qposadr[jid]
        self.dofadr = m.jnt_dofadr[jid]
        self.imu_site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, IMU_SITE)
        self._pushes = sorted(scenario.disturbances.pushes, key=lambda p: p.t_s)
        self._push_bodies = {p.body: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, p.body)
                             for p in self._pushes}
        self.tau = np.zeros(N_ACTUATED)
        self._dropped_logged = False
        # None without faults: then the loop pays one `if` in observe and one in apply.
        self.faults = FaultInjector(faults, m, self.data, self.qadr, self.dt_s,
                                    self.rng.spawn(1)[0], self.events) if faults else None
        # Spawned after the faults' stream, so that adding rangefinders leaves the rest
        # of a scenario's random draws as they were.
        mounts = self.rangefinder_mounts
        self.rays = MujocoRays(m, mounts) if mounts else None
        cfg = scenario.sensors
        self.scans = ScanModel(mounts, self.rng.spawn(1)[0] if mounts else self.rng,
                               ideal=cfg.model == "ideal", noise_scale=cfg.noise_scale)

    # -- set-up ---------------------------------------------------------------------

    def place(self, q_act: np.ndarray, torso_pitch_rad: float, x_m: float = 0.0,
              y_m: float = 0.0, yaw_rad: float = 0.0) -> None:
        """Put the robot at rest in joint posture `q_act` [rad] with its torso pitched
        `torso_pitch_rad` [rad], lowered until its lowest wheel or pad touches z = 0."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        d.qpos[self.qadr] = q_act
        d.qpos[3:7] = quat_multiply(yaw_quat(yaw_rad), pitch_quat(torso_pitch_rad))
        d.qpos[:3] = (x_m, y_m, 0.0)
        mujoco.mj_kinematics(m, d)
        low = np.inf
        for g in range(m.ngeom):
            if m.geom_bodyid[g] == 0:
                continue
            centre_z = d.geom_xpos[g, 2]
            kind = m.geom_type[g]
            if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
                # Wheel with a horizontal axle: its rim is radius below the centre.
                axis = d.geom_xmat[g].reshape(3, 3)[:, 2]
                r, half = m.geom_size[g, 0], m.geom_size[g, 1]
                bottom = centre_z - r * np.sqrt(max(0.0, 1 - axis[2] ** 2)) - half * abs(axis[2])
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                bottom = centre_z - m.geom_size[g, 0]
            else:
                continue
            low = min(low, bottom)
        d.qpos[2] = -low
        mujoco.mj_forward(m, d)
        self._scan()

    # -- the loop -------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        return self.data.time

    def observe(self) -> Observation:
        """What the controller sees this cycle (noisy, biased, delayed)."""
        obs = self.sensors.observe(self.data.sensordata[:RAW_SIZE], self.data.time,
                                   self.scans.delivered(self.data.time))
        if self.faults is not None:
            self.faults.observe(obs)
        return obs

    def apply(self, cmd: Command) -> None:
        """Send a command over the bus; the drives act on the one that arrives now, on
        their own encoders (read by the drive itself at its much faster current-loop
        rate, so neither delayed nor quantized as the bus's readings are)."""
        cmd = self.sensors.send(cmd)
        sd = self.data.sensordata
        if self.faults is None:
            self.tau = self.drives.torques(cmd, sd[self._q], sd[self._dq])
        else:
            self.tau = self.faults.torques(self.drives, cmd, sd[self._q], sd[self._dq])
        self.data.ctrl[:] = self.tau
        if self.drives.fold_changed:
            self.drives.fold_events(self.data.time, self.events)

    def step(self) -> None:
        """Advance one control period, applying any push due now.

        The step is split so that, on return, positions, velocities and sensors are
        those of the new time: the next observation is current, not a cycle old.
        Raises `RobotStopped` when MuJoCo found the state numerically unsound.
        """
        m, d = self.model, self.data
        if self._pushes:
            self._apply_pushes()
        mujoco.mj_step2(m, d)
        mujoco.mj_step1(m, d)
        if self.rays is not None:
            self._scan()
        for part, other, (x, y, z) in self.touches.started(d):
            self.events.emit(Event(d.time, "contact", f"{part} touches {other} at "
                                   f"({x:.3f}, {y:.3f}, {z:.3f}) m",
                                   {"part": part, "with": other, "point_m": [x, y, z]}))
        if self.drives.nonfinite and not self._dropped_logged:
            self._dropped_logged = True
            self.events.emit(Event(d.time, "fault", "non-finite joint command dropped"))
        if self.diverged:
            raise RobotStopped("simulation diverged: MuJoCo reset an unsound state; the run "
                               "stops here")

    def _scan(self) -> None:
        """Take the rangefinders' scans that are due now."""
        for k in self.scans.due(self.data.time):
            self.scans.take(k, self.data.time, self.rays.cast(k, self.data))

    @property
    def diverged(self) -> bool:
        """MuJoCo found the positions, velocities or accelerations numerically unsound
        (and reset the state): the run is over."""
        return bool(np.count_nonzero(self._unsound))

    def _apply_pushes(self) -> None:
        d = self.data
        d.xfrc_applied[:] = 0.0
        t = d.time
        for p in self._pushes:
            if p.t_s <= t < p.t_s + p.duration_s:
                b = self._push_bodies[p.body]
                R = d.xmat[b].reshape(3, 3)
                point = d.xpos[b] + R @ np.asarray(p.point_m)
                force = np.asarray(p.force_n, dtype=float)
                d.xfrc_applied[b, :3] += force
                d.xfrc_applied[b, 3:] += np.cross(point - d.xipos[b], force)

    # -- ground truth (evaluation only) ---------------------------------------------

    def truth(self) -> Truth:
        """The door evaluation reads this simulation's ground truth through."""
        return MujocoTruth(self)

    def contact_counts(self, group: str) -> np.ndarray:
        """Contacts found this step by each sensor of a contact group."""
        return self.data.sensordata[self.contact_slices[group]]


def _add_contact_sensors(spec: mujoco.MjSpec, tree, n_tunnels: int) -> dict[str, list[str]]:
    """Contact sensors for evaluation; returns their names by group."""
    geom, body = mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_XBODY
    groups: dict[str, list[str]] = {BODY: [], KNEE: [], FLOOR_HIT: [], TUNNEL: [],
                                    KNEE_FORCE: []}
    found = (1, 0, 1)  # data = "found", no reduction, one result: a count
    net_force = (1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE), 3, 1)  # world frame

    def add(group: str, name: str, objtype, obj: str, reftype=None, ref: str | None = None,
            data: tuple[int, int, int] = found):
        kw = {} if ref is None else {"reftype": reftype, "refname": ref}
        s = spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=objtype,
                            objname=obj, **kw)
        s.intprm[0], s.intprm[1], s.intprm[2] = data
        groups[group].append(name)

    shapes = [shape for b in tree.bodies for shape in b.shapes]
    # The unwanted contacts' sensors first and together: `TouchWatch` reads one slice.
    for shape in shapes:
        if shape.role == "body":
            add(BODY, f"contact_{shape.name}", geom, shape.name)
    for k in range(n_tunnels):
        add(TUNNEL, f"contact_{tunnel_body_name(k)}", body, tree.bodies[0].name,
            mujoco.mjtObj.mjOBJ_BODY, tunnel_body_name(k))
    for shape in shapes:
        if shape.role == "body":
            add(FLOOR_HIT, f"floor_hit_{shape.name}", geom, shape.name, geom, "floor")
        elif shape.role == "knee":
            add(KNEE, f"contact_{shape.name}", geom, shape.name)
            add(KNEE_FORCE, f"knee_force_{shape.name}", geom, shape.name, geom, "floor",
                net_force)
    return groups


