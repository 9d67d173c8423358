"""Motion planning (paper, Section 4.2.2; Figures 10, 16): a table of task-space
keyframes solved into joint trajectories that are statically stable throughout.

A keyframe (`Keyframe`) says which contacts touch the ground (drive wheels, knee pads,
wrist wheels), where the body CoM is along x in Sigma_w, the torso pitch and, while the
arms take part, where the wrist wheels are; or it is one of the models' own postures:
the crawling posture (16)-(21) and the optimal kneeling posture (27). The joint angles
come from a small whole-body inverse kinematics on the dynamics library (`Kinematics`),
solved once per robot (`plan`) at many points along each segment: the contacts a segment
keeps stay on the ground at every sample, the CoM follows its straight path and the
torso its pitch, and every sample is checked (support margin, clearance), so that the
plan is statically stable throughout by construction. Time runs along each segment by
a minimum-jerk law (`control/time_law.py`), so the robot comes to rest at every
keyframe.

Sagittal and symmetric: both sides take the same pitch joints (hip pitch, knee, shoulder
pitch, elbow); hip and shoulder rolls are interpolated between keyframes. Sigma_w puts
the drive-wheel axle midpoint at the origin, so with the wheels on flat ground a
contact's height target is its radius less R_w; the plan turns the drive wheels against
the calves so that their absolute angle, and the axle, stay put.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares

from wheelleg.control.posture import DEFAULT_TORSO_HEIGHT_M
from wheelleg.control.time_law import min_jerk
from wheelleg.models.crawl_kinematics import CRAWL_TORSO_PITCH_RAD, crawl_posture
from wheelleg.models.kneel import kneel_target
from wheelleg.models.reachability import Unreachable
from wheelleg.models.support import support_margin
from wheelleg.models.three_link import body_poses, lowest_points
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.joints import ACTUATED, INDEX, N_ACTUATED, WHEELS
from wheelleg.robot.params import RobotParams
from wheelleg.robot.rotations import axis_rotation, pitch_quat
from wheelleg.robot.tree import RobotTree, build_tree

WHEEL, KNEE, WRIST = "wheel", "knee", "wrist_wheel"
"""Contact kinds, by the joint naming their feet in `Dynamics.support_torques`."""
_FRAME = {WHEEL: "wheel", KNEE: "calf", WRIST: "wrist_wheel"}
"""Body frame of each contact kind (per side): its axis is straight above the contact."""


@dataclass(frozen=True)
class Keyframe:
    """One keyframe of a motion: where the robot is to be at rest (Sigma_w, sagittal).

    Either `pose`, a posture of the paper's models, or targets for the inverse
    kinematics: the torso pitch, the body CoM x, the knee pads' and (with `wrist_m`) the
    wrist wheels' lowest points above the ground, and the wrist wheels' x. The drive
    wheels always touch the ground. A contact touches when its height is zero.
    """

    name: str
    duration_s: float
    """Time from the previous keyframe [s] (the first keyframe's is unused)."""
    pose: str | None = None
    """'crawl' (`crawl_posture` at the default crawling height,
    `wheelleg.control.posture.DEFAULT_TORSO_HEIGHT_M`) or 'kneel' (`kneel_target`)."""
    torso_pitch_rad: float = 0.0
    """Torso pitch, + forward [rad]."""
    com_x_m: float = 0.0
    """Body CoM x in Sigma_w [m]."""
    knee_lift_m: float = 0.0
    """Height of the knee pads' lowest point above the ground [m]."""
    wrist_m: tuple[float, float] | None = None
    """Wrist wheel axle x in Sigma_w [m] and its tyre's height above the ground [m];
    None: the arms are not part of the task (their joints are interpolated)."""



# -- planning: the whole-body inverse kinematics on the dynamics library --------------


@dataclass(frozen=True)
class MotionConfig:
    """Tuning of the motion library: what a planned motion must keep, and how often a
    played one is watched (assumed values, each with its reason)."""

    min_margin_m: float = 0.02
    """Least distance of the CoM's ground projection inside the support polygon of the
    contacts a segment keeps [m] (the paper's statically stable transitions, with room
    for a centimetre or two of model error)."""
    min_clearance_m: float = 0.005
    """Least height above the ground of every shape that is not a kept contact [m]."""
    margin_every: int = 50
    """Control cycles between two estimates of the support margin while playing (one
    costs about a kinematics pass, four frame placements and the hull: every 50 ms
    watches motions that last seconds, and keeps that cost out of most cycles)."""


SAMPLES_PER_SEGMENT = 25
"""Inverse-kinematics solutions per segment, joined by cubic splines in the segment's
path parameter (4 % apart: the splines stay within micrometres of the constraints)."""
TASK_TOL_M = 5e-4
"""Largest task error (contact height, CoM, wrist) a planned sample may keep [m]."""
_PITCH_JOINTS = ("hip_pitch", "knee", "shoulder_pitch", "elbow")
"""The joints the inverse kinematics moves (both sides alike); legs first."""
_REGULARISATION = 1e-3
"""Weight of the pull toward the interpolated posture [1/rad] against task errors in
millimetres: a tie-breaker only, 1 rad off costs as much as 1 um of task error."""


def com_support_margin(dyn: Dynamics, kinds: tuple[str, ...]) -> float:
    """Support margin [m] of the body CoM's ground projection over the contacts `kinds`
    (both sides; each straight below its wheel axle or knee axis), in the posture `dyn`
    was last updated with."""
    feet = [dyn.frame_position(f"{s}_{_FRAME[k]}")[:2] for k in kinds
            for s in dyn.params.sides]
    return support_margin(np.array(feet), dyn.body_com()[:2])


class Kinematics:
    """Contact heights, CoM and feet of a sagittal posture, on the dynamics library.

    A posture is the torso pitch [rad] and the 14 joint angles [rad]; Sigma_w has the
    drive-wheel axle midpoint at its origin, R_w above flat ground.
    """

    def __init__(self, params: RobotParams) -> None:
        self.params = params
        self.dyn = Dynamics(params)
        g = params.geometry
        self.R = g.wheel_radius
        self._columns = [[INDEX[f"{s}_{j}"] for s in params.sides] for j in _PITCH_JOINTS]
        ranges = {j.name: j.range_rad for j in params.joints}
        self.bounds = np.array([ranges[f"{params.sides[0]}_{j}"] for j in _PITCH_JOINTS]).T
        self._radius = {WHEEL: g.wheel_radius, KNEE: g.knee_pad_radius,
                        WRIST: g.wrist_wheel_radius}

    def set(self, pitch_rad: float, q: np.ndarray) -> None:
        self.dyn.update(pitch_quat(pitch_rad), q)

    def lift(self, kind: str) -> float:
        """Lowest point of a contact kind above the ground [m], both sides (after `set`)."""
        z = min(self.dyn.frame_position(f"{s}_{_FRAME[kind]}")[2] for s in self.params.sides)
        return float(z + self.R - self._radius[kind])

    def tasks(self) -> np.ndarray:
        """[CoM x, knee lift, wrist x, wrist lift] [m] (after `set`)."""
        wrist = self.dyn.frame_position(f"{self.params.sides[0]}_{_FRAME[WRIST]}")
        return np.array([self.dyn.body_com()[0], self.lift(KNEE), wrist[0], self.lift(WRIST)])

    def margin(self, kinds: tuple[str, ...]) -> float:
        """Support margin [m] of the body CoM over the contacts `kinds` (after `set`)."""
        return com_support_margin(self.dyn, kinds)

    def solve(self, pitch_rad: float, q_ref: np.ndarray, target: np.ndarray,
              arms: bool, q_start: np.ndarray | None = None) -> tuple[np.ndarray, float]:
        """Joint angles [rad] that meet `target` ([CoM x, knee lift, wrist x, wrist
        lift] [m]; the wrist only with `arms`) at the torso pitch `pitch_rad`, moving
        the legs' (and with `arms` the arms') pitch joints from `q_start` (default
        `q_ref`), the rest as in `q_ref`; and the largest task error [m]."""
        # Two tasks (CoM x, knee lift) for the legs' two joints; with the arms, two more
        # (the wrist's x and lift) for theirs.
        n = 4 if arms else 2
        cols = self._columns[:n]
        x_ref = np.array([q_ref[c[0]] for c in cols])
        x0 = x_ref if q_start is None else np.array([q_start[c[0]] for c in cols])
        lo, hi = self.bounds[:, :n]
        q = q_ref.copy()

        def residual(x: np.ndarray) -> np.ndarray:
            for c, v in zip(cols, x, strict=True):
                q[c] = v
            self.set(pitch_rad, q)
            return np.concatenate(((self.tasks()[:n] - target[:n]) / 1e-3,
                                   _REGULARISATION * (x - x_ref)))

        res = least_squares(residual, np.clip(x0, lo, hi), bounds=(lo, hi), xtol=1e-12,
                            ftol=1e-12, gtol=1e-12)
        residual(res.x)
        return q.copy(), float(np.abs(res.fun[:n]).max() * 1e-3)


@dataclass(frozen=True, eq=False)
class Segment:
    """The motion from one keyframe to the next, sampled along its path s in [0, 1]."""

    start: str
    """Keyframe it starts from."""
    end: str
    """Keyframe it leads to."""
    duration_s: float
    """[s]"""
    kept: tuple[str, ...]
    """Contact kinds on the ground throughout (both ends touch)."""
    s: np.ndarray
    """Path samples [-], (n,)."""
    q_rad: np.ndarray
    """Joint angles at the samples [rad], (n, 14); the drive wheels' entries turn them
    against the calves so that their absolute angle, and the axle, stay put."""
    torso_pitch_rad: np.ndarray
    """[rad], (n,)"""
    tau_ff_nm: np.ndarray
    """Static torques of the posture on the kept contacts [N m], (n, 14)."""
    margin_m: np.ndarray
    """Support margin of the body CoM over the kept contacts [m], (n,)."""

    def __post_init__(self) -> None:
        # One cubic spline through the columns [q, tau_ff, pitch], evaluated by hand:
        # SciPy's evaluation costs some 20 us a call in overhead, four calls a cycle.
        spline = CubicSpline(self.s, np.column_stack((self.q_rad, self.tau_ff_nm,
                                                      self.torso_pitch_rad)), axis=0)
        object.__setattr__(self, "_knots", spline.x.tolist())
        object.__setattr__(self, "_coef", spline.c)  # (4, n - 1, 29), highest power first

    def at(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Joint angles [rad], their path derivative [rad/1], static torques [N m] and
        torso pitch [rad] at path parameter `s` (extrapolated by the end pieces)."""
        knots = self._knots
        i = min(max(bisect_right(knots, s) - 1, 0), len(knots) - 2)
        h = s - knots[i]
        c3, c2, c1, c0 = self._coef[:, i]
        value = ((c3 * h + c2) * h + c1) * h + c0
        n = N_ACTUATED
        slope = (3.0 * h * c3[:n] + 2.0 * c2[:n]) * h + c1[:n]
        return value[:n], slope, value[n:2 * n], float(value[2 * n])

    def reversed(self) -> Segment:
        return Segment(self.end, self.start, self.duration_s, self.kept, 1.0 - self.s[::-1],
                       self.q_rad[::-1], self.torso_pitch_rad[::-1], self.tau_ff_nm[::-1],
                       self.margin_m[::-1])


@dataclass(frozen=True, eq=False)
class MotionPlan:
    """A named motion: its segments, played one after the other."""

    name: str
    segments: tuple[Segment, ...]

    @property
    def duration_s(self) -> float:
        return sum(seg.duration_s for seg in self.segments)

    def locate(self, t_s: float) -> tuple[int, float, float]:
        """Segment index, path parameter s [-] and ds/dt [1/s] at time `t_s` [s] from
        the start (the minimum-jerk law inside each segment; held after the end)."""
        for k, seg in enumerate(self.segments):
            if t_s < seg.duration_s or k == len(self.segments) - 1:
                s, ds, _ = min_jerk(t_s / seg.duration_s)
                return k, s, ds / seg.duration_s
            t_s -= seg.duration_s
        raise AssertionError("a plan has at least one segment")

    def sample(self, t_s: float) -> tuple[int, np.ndarray, np.ndarray, np.ndarray, float]:
        """Segment index, joint angles [rad], joint rates [rad/s], static torques [N m]
        and torso pitch [rad] at time `t_s` [s]."""
        k, s, ds_dt = self.locate(t_s)
        q, dq_ds, tau, pitch = self.segments[k].at(s)
        return k, q, dq_ds * ds_dt, tau, pitch

    def reversed(self, name: str) -> MotionPlan:
        """The same path backwards, under `name`."""
        return MotionPlan(name, tuple(seg.reversed() for seg in reversed(self.segments)))


def _model_pose(name: str, params: RobotParams) -> tuple[float, np.ndarray]:
    if name == "crawl":
        return CRAWL_TORSO_PITCH_RAD, np.asarray(crawl_posture(DEFAULT_TORSO_HEIGHT_M,
                                                               params).q_rad)
    if name == "kneel":
        solution = kneel_target(params)
        return solution.torso_pitch_rad, np.asarray(solution.q_rad)
    raise ValueError(f"no model posture {name!r}")


def _touching(task: np.ndarray) -> tuple[str, ...]:
    """Contact kinds on the ground in a posture of tasks [CoM x, knee lift, wrist x,
    wrist lift] [m]."""
    return (WHEEL, *(kind for kind, lift in ((KNEE, task[1]), (WRIST, task[3]))
                     if abs(lift) < TASK_TOL_M))


def _clearance(kin: Kinematics, tree: RobotTree, pitch: float, q: np.ndarray) -> float:
    """Lowest point above the ground [m] of the torso, head and limbs in a posture."""
    kin.set(pitch, q)
    base = kin.dyn.frame_position("torso") + np.array([0.0, 0.0, kin.R])
    poses = body_poses(tree, dict(zip(ACTUATED, q, strict=True)),
                       axis_rotation((0.0, 1.0, 0.0), pitch), base)
    return min(lowest_points(tree, poses, ("body",)).values())


def plan(keyframes: tuple[Keyframe, ...], params: RobotParams, name: str = "motion",
         config: MotionConfig = MotionConfig()) -> MotionPlan:
    """Solve a keyframe table into a `MotionPlan` for `params`.

    Keyframes with targets are solved from the previous keyframe. Along each segment
    the torso pitch, the joints the tasks leave free and the task targets move
    linearly from one keyframe to the next, so the contacts touching at both ends
    (`kept`) stay on the ground. Every sample is checked (`_check`). Raises
    `Unreachable` naming the keyframe or segment where the table asks the impossible.
    """
    kin = Kinematics(params)
    tree = build_tree(params)
    poses: list[tuple[float, np.ndarray]] = []
    for key in keyframes:
        if key.pose is not None:
            poses.append(_model_pose(key.pose, params))
            continue
        target = np.array([key.com_x_m, key.knee_lift_m, *(key.wrist_m or (0.0, 0.0))])
        q, err = kin.solve(key.torso_pitch_rad, poses[-1][1], target, key.wrist_m is not None)
        if err > TASK_TOL_M:
            raise Unreachable(f"keyframe {key.name!r}: targets missed by {1e3 * err:.1f} mm")
        poses.append((key.torso_pitch_rad, q))
    return MotionPlan(name, tuple(
        _segment(keyframes[k - 1], keyframes[k], poses[k - 1], poses[k], kin, tree, config)
        for k in range(1, len(keyframes))))


def _segment(a: Keyframe, b: Keyframe, pose_a: tuple[float, np.ndarray],
             pose_b: tuple[float, np.ndarray], kin: Kinematics, tree: RobotTree,
             config: MotionConfig) -> Segment:
    """The samples from keyframe `a` to `b`, solved and checked."""
    (p0, q0), (p1, q1) = pose_a, pose_b
    kin.set(p0, q0)
    t0 = kin.tasks()
    kin.set(p1, q1)
    t1 = kin.tasks()
    touch0, touch1 = _touching(t0), _touching(t1)
    kept = tuple(c for c in touch0 if c in touch1)
    arms = WRIST in touch0 or WRIST in touch1
    feet = [f"{side}_{c}" for c in kept for side in kin.params.sides]
    where = f"segment {a.name!r} -> {b.name!r}"
    s_grid = np.linspace(0.0, 1.0, SAMPLES_PER_SEGMENT)
    n = len(s_grid)
    Q, TAU = np.zeros((n, N_ACTUATED)), np.zeros((n, N_ACTUATED))
    P, MARGIN = (1 - s_grid) * p0 + s_grid * p1, np.zeros(n)
    wheels = list(WHEELS)
    calf = [INDEX[f"{kin.params.sides[0]}_{j}"] for j in ("hip_pitch", "knee")]
    q = q0
    for i, s in enumerate(s_grid):
        target = (1 - s) * t0 + s * t1
        q, err = kin.solve(P[i], (1 - s) * q0 + s * q1, target, arms, q)
        if err > TASK_TOL_M:
            raise Unreachable(f"{where}: at s = {s:.2f} the targets are missed by "
                              f"{1e3 * err:.1f} mm")
        MARGIN[i] = _check(kin, tree, P[i], q, kept, target, f"{where}: at s = {s:.2f}",
                           config)
        kin.set(P[i], q)
        TAU[i] = kin.dyn.support_torques(feet)[0]
        Q[i] = q
        # The drive wheels turn back as the calves pitch forward: their absolute angle
        # (encoder plus calf pitch) stays, and so does the axle.
        Q[i, wheels] = -(P[i] + q[calf].sum())
    body = [j for j in range(N_ACTUATED) if j not in WHEELS]
    if np.abs(Q[-1, body] - q1[body]).max() > 1e-3:
        raise Unreachable(f"{where}: the path does not reach {b.name!r}")
    TAU[:, wheels] = 0.0
    return Segment(a.name, b.name, b.duration_s, kept, s_grid, Q, P, TAU, MARGIN)


def _check(kin: Kinematics, tree: RobotTree, pitch: float, q: np.ndarray,
           kept: tuple[str, ...], target: np.ndarray, where: str, config: MotionConfig) -> float:
    """The support margin [m] of a planned sample, after checking it: at least
    `config.min_margin_m`, torso, head and limbs at least `config.min_clearance_m` off
    the ground, and
    the contacts not kept that high too, or as high as their target (a contact coming
    down or leaving is near the ground only at that end of its segment)."""
    body = _clearance(kin, tree, pitch, q)
    kin.set(pitch, q)
    margin = kin.margin(kept)
    if margin < config.min_margin_m:
        raise Unreachable(f"{where} the CoM is {1e3 * margin:.0f} mm inside the support of "
                          f"{', '.join(kept)}")
    free = [(c, kin.lift(c), lift) for c, lift in ((KNEE, target[1]), (WRIST, target[3]))
            if c not in kept]
    clearance = config.min_clearance_m
    low = [c for c, lift, goal in free if lift < min(clearance, goal) - TASK_TOL_M]
    if body < clearance or low:
        what = "the body" if body < clearance else low[0]
        raise Unreachable(f"{where} {what} comes too close to the ground")
    return margin
