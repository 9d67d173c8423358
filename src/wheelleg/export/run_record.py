"""A run folder read back as what viewers show: the robot's pose, its CoM, the modes,
the events and every telemetry signal, on the run's simulated-time line.

The pose of each body comes from the telemetry (base position, torso attitude, every
actuated joint's angle; the passive wrist wheels, which are not logged, at zero) through
the forward kinematics of the scenario's own robot (`true_params`: its link lengths)
in its world, whose fixed geometry (tunnels, boxes, slopes) comes along.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from wheelleg.eval.telemetry import read_telemetry
from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.mjcf import robot_spec
from wheelleg.robot.rotations import rpy_to_quat
from wheelleg.scenarios import ScenarioError, load_scenario
from wheelleg.scenarios.schema import Scenario
from wheelleg.sim.truth import true_params
from wheelleg.sim.world import build_world

DEFAULT_RATE_HZ = 100.0
"""Samples per simulated second exported (the telemetry has 1000): enough to follow
the fastest motion (a fall) in a viewer, a tenth of the file."""


class RunError(Exception):
    """A run folder that cannot be exported: one line naming the file and the problem."""


@dataclass(frozen=True)
class Geom:
    """A shape fixed to a body (or, `body` None, to the world)."""

    body: str | None
    name: str
    kind: str
    """'box', 'sphere', 'capsule', 'cylinder' or 'plane'."""
    size: tuple[float, float, float]
    """MuJoCo's geom size: half extents (box), radius (sphere), radius and half length
    (capsule, cylinder, along the shape's z) [m]."""
    pos: tuple[float, float, float]
    """In the body (world) frame [m]."""
    quat_wxyz: tuple[float, float, float, float]
    rgba: tuple[float, float, float, float]


_KINDS = {mujoco.mjtGeom.mjGEOM_BOX: "box", mujoco.mjtGeom.mjGEOM_SPHERE: "sphere",
          mujoco.mjtGeom.mjGEOM_CAPSULE: "capsule", mujoco.mjtGeom.mjGEOM_CYLINDER: "cylinder",
          mujoco.mjtGeom.mjGEOM_PLANE: "plane"}


@dataclass(frozen=True)
class RunRecord:
    """What the exporters write, sampled at `time_s`."""

    scenario: str
    time_s: np.ndarray
    """(n,) sample times [s]."""
    bodies: list[str]
    """Robot bodies, parents first."""
    body_pos: np.ndarray
    """(n, bodies, 3) world position of each body frame [m]."""
    body_quat_wxyz: np.ndarray
    """(n, bodies, 4) world attitude of each body frame."""
    com: np.ndarray
    """(n, 3) body CoM (all but the drive wheels) in the world [m]."""
    signals: dict[str, np.ndarray]
    """Every numeric telemetry column at the sample times (units in the name)."""
    modes: list[tuple[float, str]]
    """(time [s], mode) at the start and at every change, at the telemetry's 1 kHz."""
    events: list[dict]
    """events.jsonl as written."""
    geoms: list[Geom]
    """The robot's shapes in their bodies' frames, then the world's fixed ones."""


def _scenario(run: Path, metrics: dict, scenario: str | None) -> Scenario:
    name = scenario or metrics.get("scenario")
    if not isinstance(name, str):
        raise RunError(f"{run / 'metrics.json'}: no scenario name")
    try:
        return load_scenario(name)
    except ScenarioError as e:
        hint = "" if scenario else " (give the scenario's YAML file with --scenario)"
        raise RunError(f"{e}{hint}") from None


def _geoms(m: mujoco.MjModel) -> list[Geom]:
    """The model's geoms, the robot's first; a tunnel's are in the world frame (its body
    sits at the origin)."""
    out = []
    for g in range(m.ngeom):
        b = int(m.geom_bodyid[g])
        robot = m.body_rootid[b] == 1
        out.append(Geom(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) if robot else None,
                        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}",
                        _KINDS.get(int(m.geom_type[g]), "other"),
                        tuple(m.geom_size[g].tolist()), tuple(m.geom_pos[g].tolist()),
                        tuple(m.geom_quat[g].tolist()), tuple(m.geom_rgba[g].tolist())))
    # Robot shapes first, in body order, then the world's.
    return sorted(out, key=lambda geom: geom.body is None)


def check_run_dir(run_dir: Path) -> None:
    """Raise RunError unless `run_dir` holds a run's metrics and telemetry."""
    if not run_dir.is_dir():
        raise RunError(f"{run_dir}: no such run folder")
    for name in ("metrics.json", "telemetry.parquet"):
        if not (run_dir / name).exists():
            raise RunError(f"{run_dir}: not a run folder (no {name})")


def load_run(run_dir: Path, rate_hz: float = DEFAULT_RATE_HZ,
             scenario: str | None = None) -> RunRecord:
    """Read `run_dir` and sample it at `rate_hz` [1/s]; `scenario` (a built-in name or
    a YAML path) overrides the one named in metrics.json. Raises RunError."""
    check_run_dir(run_dir)
    if not rate_hz > 0:
        raise RunError(f"--rate {rate_hz:g}: must be above 0 samples/s")
    try:
        metrics = json.loads((run_dir / "metrics.json").read_text())
        tel = read_telemetry(run_dir / "telemetry.parquet")
    except (OSError, ValueError) as e:  # pyarrow's errors are ValueErrors too
        raise RunError(f"{run_dir}: unreadable run folder ({type(e).__name__}: {e})") from None
    if len(tel.get("time_s", ())) == 0:
        raise RunError(f"{run_dir / 'telemetry.parquet'}: no rows")
    sc = _scenario(run_dir, metrics, scenario)
    spec = robot_spec(true_params(sc))
    build_world(spec, sc.world)
    m = spec.compile()
    d = mujoco.MjData(m)

    t = tel["time_s"]
    step = max(1, round(1.0 / (rate_hz * float(np.median(np.diff(t))))) if len(t) > 1 else 1)
    rows = np.unique(np.append(np.arange(0, len(t), step), len(t) - 1))
    quat = rpy_to_quat(tel["torso_roll_rad"][rows], tel["torso_pitch_rad"][rows],
                     tel["torso_yaw_rad"][rows])
    base = np.column_stack([tel[f"base_{a}_m"][rows] for a in "xyz"])
    jadr = [m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)] for n in ACTUATED]
    joints = np.column_stack([tel[f"q_{n}"][rows] for n in ACTUATED])
    robot = [b for b in range(1, m.nbody) if m.body_rootid[b] == 1]
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b) for b in robot]
    pos = np.empty((len(rows), len(robot), 3))
    att = np.empty((len(rows), len(robot), 4))
    for i in range(len(rows)):
        d.qpos[:3], d.qpos[3:7] = base[i], quat[i]
        d.qpos[jadr] = joints[i]
        mujoco.mj_kinematics(m, d)
        pos[i], att[i] = d.xpos[robot], d.xquat[robot]

    mode = tel["mode"]
    changes = np.flatnonzero(np.r_[True, mode[1:] != mode[:-1]])
    events_path = run_dir / "events.jsonl"
    events = ([json.loads(line) for line in events_path.read_text().splitlines() if line]
              if events_path.exists() else [])
    signals = {k: np.asarray(v[rows], dtype=float) for k, v in tel.items()
               if k not in ("time_s", "mode") and np.issubdtype(np.asarray(v).dtype, np.number)}
    return RunRecord(
        scenario=sc.name, time_s=t[rows], bodies=names,
        body_pos=pos, body_quat_wxyz=att,
        com=np.column_stack([tel[f"com_world_{a}_m"][rows] for a in "xyz"]),
        signals=signals, modes=[(float(t[k]), str(mode[k])) for k in changes],
        events=events, geoms=_geoms(m))
