"""PyBullet backend: the same robot, world, sensors and drives on a second physics engine.

The robot comes from the exported URDF (`robot.urdf`, capsules as PyBullet's
`<capsule>`), loaded with its inertias; the world from the scenario's boxes
(`scenarios.geometry.world_boxes`). Everything that is not physics is shared with the
MuJoCo backend: the sensor path on the raw readings (`sim.sensing`), the drive model
(`sim.drives`), the truth's columns (`sim.truth_columns`). So a difference between the
engines' runs is a difference of their physics: contact model, solver, integrator.

What PyBullet does not model as MuJoCo does, and how it is bridged (docs/engines.md):
- friction is per link and combined by product, MuJoCo's per geom and by maximum: each
  robot link gets the larger of its own and the world's friction, the world 1, which is
  MuJoCo's maximum exactly; the calf link, with the knee pad and the shin on it, gets the
  pad's. MuJoCo's torsional and rolling friction are off (condim 3), so are PyBullet's;
- no rotor armature (the URDF has none): the legs' and arms' reflected rotor inertia
  (`JointSpec.armature_kgm2`) is missing, which the explicit PD of the drives feels;
- the accelerometer is the finite difference of the IMU site's velocity over the step.

Scenarios with injected faults are refused (`check_scenario`): the fault injector
seizes joints by MuJoCo's equality constraints.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import replace

import numpy as np

from wheelleg.control.events import Event, EventList, EventSink
from wheelleg.control.types import Command, Observation
from wheelleg.interface import Robot, RobotStopped
from wheelleg.robot.joints import ACTUATED, N_ACTUATED
from wheelleg.robot.mjcf import TIMESTEP_S
from wheelleg.robot.params import DEFAULT, GRAVITY_MPS2, Inertial, RobotParams
from wheelleg.robot.rotations import (
    pitch_quat,
    quat_matrix,
    quat_multiply,
    wxyz,
    xyzw,
    yaw_quat,
)
from wheelleg.robot.shapes import GEOM_ROW, ShapeSet
from wheelleg.robot.tree import IMU_SITE, ROOT, RobotTree, build_tree
from wheelleg.robot.urdf import urdf_string
from wheelleg.scenarios.geometry import world_boxes
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.drives import Drives
from wheelleg.sim.sensing import RAW, RAW_SIZE, SensorModel
from wheelleg.sim.truth import CHUNK_ROWS, Truth, true_params
from wheelleg.sim.truth_columns import (
    BODY,
    CONTACT_GROUPS,
    FLOOR_HIT,
    KNEE,
    TUNNEL,
    TrueRows,
    TruthColumns,
    truth_bodies,
)

ENGINE = "pybullet"


@contextmanager
def _silent() -> Iterator[None]:
    """Standard output and error closed at the file descriptor: PyBullet's C code
    prints its build time on import and `argv[0]=` on connecting, into a run's or a
    campaign's output."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    with open(os.devnull, "w") as null:
        os.dup2(null.fileno(), 1)
        os.dup2(null.fileno(), 2)
    try:
        yield
    finally:
        for fd, copy in enumerate(saved, start=1):
            os.dup2(copy, fd)
            os.close(copy)


def _connect():
    """PyBullet's module and a physics server of this process's own, quietly (the
    client disconnects it when it is collected: a campaign worker's trials do not pile
    up servers)."""
    with _silent():
        import pybullet
        from pybullet_utils.bullet_client import BulletClient

        return pybullet, BulletClient(connection_mode=pybullet.DIRECT)


_GROUP = {g: k for k, g in enumerate(CONTACT_GROUPS)}
_FEET_ROLES = ("wheel", "wrist_wheel", "knee")
"""Shapes a robot at rest stands on (`place` lowers the lowest of them onto the floor)."""


def check_scenario(scenario: Scenario) -> str | None:
    """Why this backend cannot run `scenario` (the key and the reason), or None."""
    if scenario.disturbances.faults:
        return ("disturbances.faults: injected faults run on the MuJoCo engine only (a "
                "seized joint is a MuJoCo equality constraint)")
    if scenario.sensors.rangefinders:
        return ("sensors.rangefinders: the rangefinders (and the autonomy that reads them) "
                "are simulated on the MuJoCo engine only")
    return None


def _with_com_offset(tree: RobotTree, offset_m) -> RobotTree:
    """The tree with the torso's CoM moved by `offset_m` [m] (a scenario perturbation)."""
    torso = tree.bodies[0]
    com = tuple(np.add(torso.inertial.com_m, offset_m).tolist())
    inertial = Inertial(torso.inertial.mass_kg, com, torso.inertial.inertia_kgm2)
    return replace(tree, bodies=[replace(torso, inertial=inertial), *tree.bodies[1:]])


class PybulletSimulation(Robot):
    """The scenario's world with the (perturbed) robot in it, on PyBullet. What happens
    to the simulated robot (unwanted contacts starting, a non-finite command dropped)
    goes to `events`."""

    def __init__(self, scenario: Scenario, seed: int | None = None,
                 nominal: RobotParams = DEFAULT, events: EventSink | None = None) -> None:
        reason = check_scenario(scenario)
        if reason is not None:
            raise ValueError(reason)
        self.scenario = scenario
        self.events = EventList() if events is None else events
        self.params = p = true_params(scenario, nominal)
        self.rng = np.random.default_rng(scenario.seed if seed is None else seed)
        self.dt_s = TIMESTEP_S
        self.tree = tree = _with_com_offset(build_tree(p), scenario.robot.perturbation.com_offset_m)
        self.pb, self.bullet = _connect()
        b = self.bullet
        b.setGravity(0.0, 0.0, -GRAVITY_MPS2)
        b.setPhysicsEngineParameter(fixedTimeStep=self.dt_s, numSubSteps=0,
                                    deterministicOverlappingPairs=1)
        with tempfile.TemporaryDirectory(prefix="wheelleg-urdf-") as tmp:
            path = os.path.join(tmp, "bhr_w.urdf")
            with open(path, "w", encoding="utf-8") as f:
                f.write(urdf_string(p, tree, capsules=True))
            self.robot = b.loadURDF(path, flags=(self.pb.URDF_USE_INERTIA_FROM_FILE
                                                 | self.pb.URDF_USE_IMPLICIT_CYLINDER
                                                 | self.pb.URDF_MAINTAIN_LINK_ORDER))
        n_links = b.getNumJoints(self.robot)
        self.link = {b.getJointInfo(self.robot, j)[12].decode(): j for j in range(n_links)}
        self.link[ROOT] = -1
        joint = {b.getJointInfo(self.robot, j)[1].decode(): j for j in range(n_links)}
        self.joints = [joint[name] for name in ACTUATED]
        """PyBullet joint index of each actuated joint, `ACTUATED` order."""
        self.ankles = [joint[f"{s}_ankle_fixed"] for s in p.sides]
        for j in self.ankles:
            b.enableJointForceTorqueSensor(self.robot, j, True)
        # Joints are free but for their URDF damping: no default velocity motors, and
        # none of PyBullet's default link damping (MuJoCo has neither).
        every = list(range(n_links))
        b.setJointMotorControlArray(self.robot, every, self.pb.VELOCITY_CONTROL,
                                    forces=[0.0] * n_links)
        mu = scenario.world.ground.friction
        c = p.contact
        friction = {"wheel": c.wheel_friction[0], "wrist_wheel": c.wheel_friction[0],
                    "knee": c.pad_friction[0], "body": c.body_friction[0]}
        for body in tree.bodies:
            roles = {s.role for s in body.shapes}
            role = next((r for r in ("knee", "wheel", "wrist_wheel") if r in roles), "body")
            b.changeDynamics(self.robot, self.link[body.name], linearDamping=0.0,
                             angularDamping=0.0, lateralFriction=max(friction[role], mu),
                             spinningFriction=0.0, rollingFriction=0.0, restitution=0.0)
        self._build_world()
        self._shapes(tree)
        self.drives = Drives(p, scenario.robot.perturbation.torque_limit_scale, self.dt_s)
        self.sensors = SensorModel(scenario.sensors, self.rng, self.dt_s)
        self._raw = np.zeros(RAW_SIZE)
        self._imu_offset = np.asarray(dict(tree.bodies[0].sites)[IMU_SITE], dtype=float)
        self._torso_com = np.asarray(tree.bodies[0].inertial.com_m, dtype=float)
        self._masses = np.array([b.getDynamicsInfo(self.robot, j)[0]
                                 for j in range(-1, n_links)])
        self.total_mass_kg = float(self._masses.sum())
        """The robot's mass as PyBullet has it [kg]."""
        self._pushes = sorted(scenario.disturbances.pushes, key=lambda q: q.t_s)
        self.tau = np.zeros(N_ACTUATED)
        self.time = 0.0
        self._dropped_logged = False
        self._touching: set[tuple[int, int]] = set()
        self.contacts = np.zeros(len(CONTACT_GROUPS))
        """This step's contacts found in each of `CONTACT_GROUPS`."""
        self.knee_force_n = 0.0
        """The ground's vertical force on the knee pads this step [N]."""
        self._v_imu: np.ndarray | None = None
        self._read_state()

    # -- set-up ---------------------------------------------------------------------

    def _build_world(self) -> None:
        b = self.bullet
        plane = b.createCollisionShape(self.pb.GEOM_PLANE)
        self.floor = b.createMultiBody(0.0, plane)
        self.world_names = {self.floor: "floor"}
        """Name of each world body, for the contact events."""
        self.tunnel_bodies: set[int] = set()
        for box in world_boxes(self.scenario.world):
            shape = b.createCollisionShape(self.pb.GEOM_BOX, halfExtents=box.half_m)
            body = b.createMultiBody(0.0, shape, basePosition=box.centre_m,
                                     baseOrientation=xyzw(box.quat).tolist())
            self.world_names[body] = box.name
            if box.kind == "tunnel":
                self.tunnel_bodies.add(body)
        # The world is 1 everywhere: the robot links carry the pair's friction.
        for body in self.world_names:
            b.changeDynamics(body, -1, lateralFriction=1.0, spinningFriction=0.0,
                             rollingFriction=0.0, restitution=0.0)

    def _shapes(self, tree: RobotTree) -> None:
        """The collision shapes of the tree, each with its link and pose in the link."""
        shapes = [(body.name, s) for body in tree.bodies for s in body.shapes]
        self.shape_names = [s.name for _, s in shapes]
        self.shape_roles = [s.role for _, s in shapes]
        self.shape_link = [self.link[name] for name, _ in shapes]
        self.shape_kind = [s.kind for _, s in shapes]
        self.shape_size = np.array([(*s.size, 0.0, 0.0)[:3] for _, s in shapes])
        self.shape_pos = np.array([s.pos for _, s in shapes])
        self.shape_rot = np.array([quat_matrix(s.quat) for _, s in shapes])
        self.shape_set = ShapeSet(self.shape_kind, self.shape_size)
        self._link_shapes: dict[int, list[int]] = {}
        for i, link in enumerate(self.shape_link):
            self._link_shapes.setdefault(link, []).append(i)
        self._feet = [i for i, r in enumerate(self.shape_roles) if r in _FEET_ROLES]
        self._links = sorted(set(self.link.values()) - {-1})
        # Row of each shape's link in `frames` (the torso first, then the links in order).
        self._shape_row = np.array([0 if k == -1 else 1 + self._links.index(k)
                                    for k in self.shape_link])

    def place(self, q_act: np.ndarray, torso_pitch_rad: float, x_m: float = 0.0,
              y_m: float = 0.0, yaw_rad: float = 0.0) -> None:
        """Put the robot at rest in joint posture `q_act` [rad] with its torso pitched
        `torso_pitch_rad` [rad], lowered until its lowest wheel or pad touches z = 0."""
        b = self.bullet
        for j in range(b.getNumJoints(self.robot)):
            b.resetJointState(self.robot, j, 0.0, 0.0)
        for j, q in zip(self.joints, q_act, strict=True):
            b.resetJointState(self.robot, j, float(q), 0.0)
        quat = quat_multiply(yaw_quat(yaw_rad), pitch_quat(torso_pitch_rad))
        self._set_base(np.array([x_m, y_m, 0.0]), quat)
        poses = self.shape_poses()
        low = min(self._lowest(poses, i) for i in self._feet)
        self._set_base(np.array([x_m, y_m, -low]), quat)
        self.time = 0.0
        self._v_imu = None
        self._read_state()

    def _set_base(self, frame_m: np.ndarray, quat: np.ndarray) -> None:
        """Torso frame at `frame_m` [m] with attitude `quat` (w, x, y, z), at rest."""
        com = frame_m + quat_matrix(quat) @ self._torso_com
        self.bullet.resetBasePositionAndOrientation(self.robot, com.tolist(),
                                                    xyzw(quat).tolist())
        self.bullet.resetBaseVelocity(self.robot, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0])

    def _lowest(self, poses: np.ndarray, i: int) -> float:
        """Height [m] of the lowest point of foot shape `i` (a cylinder or a sphere)."""
        r = self.shape_size[i, 0]
        if self.shape_kind[i] == "sphere":
            return float(poses[i, 2] - r)
        axis_z = poses[i, 3:].reshape(3, 3)[2, 2]
        return float(poses[i, 2] - r * np.sqrt(max(0.0, 1 - axis_z ** 2))
                     - self.shape_size[i, 1] * abs(axis_z))

    # -- state ----------------------------------------------------------------------

    def _read_state(self) -> None:
        """The true state after a step: joints, base, the raw sensor readings."""
        b, raw = self.bullet, self._raw
        states = b.getJointStates(self.robot, self.joints)
        self.q = np.array([s[0] for s in states])
        self.dq = np.array([s[1] for s in states])
        com, orn = b.getBasePositionAndOrientation(self.robot)
        v, w = b.getBaseVelocity(self.robot)
        quat = wxyz(orn)
        R = quat_matrix(quat)
        self.base_quat, self.base_R = quat, R
        self.base_frame = np.asarray(com) - R @ self._torso_com
        w = np.asarray(w)
        v_imu = np.asarray(v) + np.cross(w, R @ (self._imu_offset - self._torso_com))
        accel = np.zeros(3) if self._v_imu is None else (v_imu - self._v_imu) / self.dt_s
        self._v_imu = v_imu
        raw[RAW["imu_quat"]] = quat
        raw[RAW["imu_gyro"]] = R.T @ w
        raw[RAW["imu_accel"]] = R.T @ (accel + np.array([0.0, 0.0, GRAVITY_MPS2]))
        raw[RAW["q"]] = self.q
        raw[RAW["dq"]] = self.dq
        ft = raw[RAW["ankle_ft"]].reshape(2, 2, 3)
        for k, s in enumerate(b.getJointStates(self.robot, self.ankles)):
            # PyBullet's joint reaction: the calf's on the wheel assembly, in the
            # ankle's axes (MuJoCo's force-torque sensor's convention, checked at rest).
            ft[k, 0] = s[2][:3]
            ft[k, 1] = s[2][3:]

    def frames(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every link's frame origin [m] and rotation, the torso's first ((L + 1, 3),
        (L + 1, 3, 3)), and the robot's CoM [m] (3,), now."""
        states = self.bullet.getLinkStates(self.robot, self._links,
                                           computeForwardKinematics=True)
        pos = np.array([self.base_frame, *(s[4] for s in states)])
        quat = np.array([(0.0, 0.0, 0.0, 1.0), *(s[5] for s in states)])[:, [3, 0, 1, 2]]
        R = quat_matrix(quat)
        R[0] = self.base_R
        coms = np.array([self.bullet.getBasePositionAndOrientation(self.robot)[0],
                         *(s[0] for s in states)])
        return pos, R, self._masses @ coms / self.total_mass_kg

    def shape_poses(self, frames: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                    ) -> np.ndarray:
        """World pose of every robot collision shape (from `frames`, read now when
        None), (n, GEOM_ROW)."""
        pos, R, _ = self.frames() if frames is None else frames
        link = self._shape_row
        out = np.empty((len(link), GEOM_ROW))
        out[:, :3] = pos[link] + np.einsum("nij,nj->ni", R[link], self.shape_pos)
        out[:, 3:] = np.matmul(R[link], self.shape_rot).reshape(-1, 9)
        return out

    # -- the loop -------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        """Simulated time [s]."""
        return self.time

    def observe(self) -> Observation:
        """What the controller sees this cycle (noisy, biased, delayed)."""
        return self.sensors.observe(self._raw, self.time)

    def apply(self, cmd: Command) -> None:
        """Send a command over the bus; the drives act on the one that arrives now, on
        their own (undelayed) encoders."""
        cmd = self.sensors.send(cmd)
        self.tau = self.drives.torques(cmd, self.q, self.dq)
        self.bullet.setJointMotorControlArray(self.robot, self.joints, self.pb.TORQUE_CONTROL,
                                              forces=self.tau.tolist())
        if self.drives.fold_changed:
            self.drives.fold_events(self.time, self.events)

    def step(self) -> None:
        """Advance one control period, applying any push due now. Raises
        `RobotStopped` when the state is no longer finite."""
        b = self.bullet
        if self._pushes:
            self._apply_pushes()
        b.stepSimulation()
        self.time = round(self.time + self.dt_s, 9)
        self._read_state()
        self._contacts()
        if self.drives.nonfinite and not self._dropped_logged:
            self._dropped_logged = True
            self.events.emit(Event(self.time, "fault", "non-finite joint command dropped"))
        if not (np.isfinite(self._raw).all() and np.isfinite(self.base_frame).all()):
            raise RobotStopped("simulation diverged: PyBullet's state is no longer finite; "
                               "the run stops here")

    def _apply_pushes(self) -> None:
        t = self.time
        for push in self._pushes:
            if push.t_s <= t < push.t_s + push.duration_s:
                link = self.link[push.body]
                if link == -1:
                    pos, R = self.base_frame, self.base_R
                else:
                    s = self.bullet.getLinkState(self.robot, link, computeForwardKinematics=True)
                    pos, R = np.asarray(s[4]), quat_matrix(wxyz(s[5]))
                point = pos + R @ np.asarray(push.point_m)
                self.bullet.applyExternalForce(self.robot, link, list(push.force_n),
                                               point.tolist(), self.pb.WORLD_FRAME)

    def _contacts(self) -> None:
        """Count this step's contacts by group, the knee pads' ground force, and name
        the unwanted contacts that start (torso, head or a limb on anything, anything
        on a tunnel)."""
        counts = self.contacts
        counts[:] = 0.0
        knee_force = 0.0
        now: set[tuple[int, int]] = set()
        poses = None
        for c in self.bullet.getContactPoints(bodyA=self.robot):
            if c[8] > 0.0:  # kept in the manifold, not touching
                continue
            other, link = c[2], c[3]
            shapes = self._link_shapes.get(link, [])
            if len(shapes) > 1:
                poses = self.shape_poses() if poses is None else poses
                shape = min(shapes, key=lambda i: self._distance(poses[i], i, c[5]))
            elif shapes:
                shape = shapes[0]
            else:
                continue
            role = self.shape_roles[shape]
            tunnel = other in self.tunnel_bodies
            if role == "body":
                counts[_GROUP[BODY]] += 1
                if other == self.floor:
                    counts[_GROUP[FLOOR_HIT]] += 1
            elif role == "knee":
                counts[_GROUP[KNEE]] += 1
                if other == self.floor:
                    knee_force += c[9] * c[7][2]
            if tunnel:
                counts[_GROUP[TUNNEL]] += 1
            if role == "body" or tunnel:
                pair = (shape, other)
                if pair not in now and pair not in self._touching:
                    x, y, z = c[5]
                    name, with_ = self.shape_names[shape], self.world_names.get(other, str(other))
                    self.events.emit(Event(self.time, "contact",
                                           f"{name} touches {with_} at ({x:.3f}, {y:.3f}, "
                                           f"{z:.3f}) m",
                                           {"part": name, "with": with_, "point_m": [x, y, z]}))
                now.add(pair)
        self._touching = now
        self.knee_force_n = knee_force

    def _distance(self, pose: np.ndarray, i: int, point) -> float:
        """Distance [m] of `point` from the surface of shape `i` at `pose` (0 inside):
        which of a link's shapes a contact point lies on."""
        R = pose[3:].reshape(3, 3)
        local = R.T @ (np.asarray(point) - pose[:3])
        kind, size = self.shape_kind[i], self.shape_size[i]
        if kind == "sphere":
            return max(0.0, float(np.linalg.norm(local)) - size[0])
        if kind == "box":
            return float(np.linalg.norm(np.maximum(np.abs(local) - size, 0.0)))
        axial = max(0.0, abs(local[2]) - size[1])
        radial = float(np.hypot(local[0], local[1]))
        if kind == "capsule":
            return max(0.0, float(np.hypot(radial, axial)) - size[0])
        return float(np.hypot(max(0.0, radial - size[0]), axial))

    # -- ground truth (evaluation only) ---------------------------------------------

    def truth(self) -> Truth:
        """The door evaluation reads this simulation's ground truth through."""
        return PybulletTruth(self)


class PybulletTruth(Truth):
    """The true state of a `PybulletSimulation`, copied every cycle, derived per chunk."""

    def __init__(self, sim: PybulletSimulation) -> None:
        self.sim = sim
        self.params = sim.params
        # Rows in `PybulletSimulation.frames` of the bodies the truth needs.
        self._bodies = [0 if sim.link[name] == -1 else 1 + sim._links.index(sim.link[name])
                        for name in truth_bodies(sim.params)]
        wheels = np.array([sim._masses[sim.link[f"{s}_wheel"] + 1] for s in sim.params.sides])
        self._derive = TruthColumns(sim.params, sim.dt_s, sim.total_mass_kg, wheels,
                                    sim.shape_set, sim.scenario.world.tunnels)
        self._rows = TrueRows.zeros(CHUNK_ROWS, len(sim.shape_link))

    def capture(self, row: int) -> None:
        sim, r = self.sim, self._rows
        r.tau[row] = sim.tau
        r.heat[row] = sim.drives.heat
        r.quat[row] = sim.base_quat
        r.q[row] = sim.q
        r.dq[row] = sim.dq
        frames = sim.frames()
        r.bodies[row] = frames[0][self._bodies]
        r.com[row] = frames[2]
        r.contacts[row] = sim.contacts
        r.knee_force[row] = sim.knee_force_n
        r.geoms[row] = sim.shape_poses(frames)

    def columns(self, n: int) -> dict[str, np.ndarray]:
        return self._derive(self._rows.head(n))
