"""The motion library (paper, Section 4.2.2, Experiment 5.4; Figures 10, 16): the
minimum-jerk law, the planned crawl<->kneel trajectories checked sample by sample on the
dynamics library, and both motions played in closed loop on the simulated robot."""

from __future__ import annotations

from dataclasses import replace
from math import pi

import numpy as np
import pytest
from scipy.interpolate import CubicSpline
from scipy.spatial import ConvexHull

from closed_loop import one_controller_loop
from reference_fk import com_and_mass, lowest, origin, pitch, pose, world_transforms
from wheelleg.control.motion_library import CRAWL_TO_KNEEL, motion
from wheelleg.control.motion_plan import KNEE, WHEEL, WRIST, Kinematics, MotionConfig, plan
from wheelleg.control.motion_player import MotionPlayer
from wheelleg.control.time_law import min_jerk
from wheelleg.control.types import Mode
from wheelleg.eval.metrics import FOOT_CONTACT_Z_M, support_margins
from wheelleg.eval.runner import run_scenario
from wheelleg.models.crawl_kinematics import crawl_posture
from wheelleg.models.kneel import kneel_target, stable_region
from wheelleg.models.reachability import Unreachable
from wheelleg.models.support import support_margin
from wheelleg.models.three_link import body_poses, lowest_points
from wheelleg.robot.joints import ACTUATED, INDEX, WHEELS
from wheelleg.robot.params import DEFAULT
from wheelleg.robot.rotations import axis_rotation
from wheelleg.robot.tree import build_tree
from wheelleg.scenarios import load_scenario
from wheelleg.viz.plots import plot_support_margin

G = DEFAULT.geometry
TREE = build_tree(DEFAULT)
FORWARD = motion("crawl_to_kneel", DEFAULT)
BACKWARD = motion("kneel_to_crawl", DEFAULT)
CRAWL = np.asarray(crawl_posture(0.35).q_rad)
KNEEL = kneel_target(DEFAULT)
BODY_JOINTS = [i for i, n in enumerate(ACTUATED) if not n.endswith("_wheel")]
GROUND_Z = {WHEEL: 0.0, KNEE: G.knee_pad_radius - G.wheel_radius,
            WRIST: G.wrist_wheel_radius - G.wheel_radius}
"""Axis height in Sigma_w of each contact kind touching flat ground [m]."""
FRAME = {WHEEL: "wheel", KNEE: "calf", WRIST: "wrist_wheel"}


# -- the minimum-jerk law ---------------------------------------------------------------


def test_min_jerk_starts_and_ends_at_rest():
    for u, s in ((0.0, 0.0), (1.0, 1.0), (0.5, 0.5)):
        assert min_jerk(u)[0] == pytest.approx(s)
    for u in (0.0, 1.0):
        assert min_jerk(u)[1:] == pytest.approx((0.0, 0.0))
    # Clamped outside [0, 1]: the motion holds its ends.
    assert min_jerk(-0.5) == min_jerk(0.0) and min_jerk(1.5) == min_jerk(1.0)
    # The derivatives are those of the position (central differences).
    h = 1e-6
    for u in np.linspace(0.05, 0.95, 7):
        assert min_jerk(u)[1] == pytest.approx((min_jerk(u + h)[0] - min_jerk(u - h)[0])
                                               / (2 * h), rel=1e-6)
        assert min_jerk(u)[2] == pytest.approx((min_jerk(u + h)[1] - min_jerk(u - h)[1])
                                               / (2 * h), rel=1e-5, abs=1e-6)
    # Peak rate 1.875 at mid-time: the minimum-jerk profile's.
    assert min_jerk(0.5)[1] == pytest.approx(1.875)


def test_support_margin_on_hand_made_polygons():
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.5, 0.5]])
    assert support_margin(square, np.array([0.5, 0.5])) == pytest.approx(0.5)
    assert support_margin(square, np.array([0.9, 0.5])) == pytest.approx(0.1)
    assert support_margin(square, np.array([1.3, 0.5])) == pytest.approx(-0.3)
    segment = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert support_margin(segment, np.array([0.5, 0.2])) == pytest.approx(-0.2)
    # Collinear contacts are a segment, a repeated one is one point.
    line = np.array([[0.0, 0.0], [2.0, 1.0], [1.0, 0.5]])
    assert support_margin(line, np.array([3.0, 1.0])) == pytest.approx(-1.0)
    assert support_margin(np.array([[1.0, 1.0], [1.0, 1.0]]), np.zeros(2)) == \
        pytest.approx(-np.sqrt(2.0))
    assert support_margin(np.zeros((0, 2)), np.zeros(2)) == -np.inf


def test_support_margin_agrees_with_qhull():
    """Against SciPy's Qhull on random contact sets: the least distance beyond a facet
    line, positive inside."""
    rng = np.random.default_rng(3)
    for _ in range(500):
        pts = rng.uniform(-1.0, 1.0, (rng.integers(3, 8), 2))
        p = rng.uniform(-1.5, 1.5, 2)
        eq = ConvexHull(pts).equations
        assert support_margin(pts, p) == pytest.approx(-(eq[:, :2] @ p + eq[:, 2]).max(),
                                                       abs=1e-8)


# -- the plans, sample by sample --------------------------------------------------------


def dense(plan_, step_s: float = 0.01):
    """(time [s], segment, joints [rad], torso pitch [rad]) every `step_s` along a plan."""
    for t in np.arange(0.0, plan_.duration_s + 1e-9, step_s):
        k, q, _, _, p = plan_.sample(float(t))
        yield float(t), plan_.segments[k], q, p


def test_crawl_to_kneel_keeps_its_contacts_and_its_balance_at_every_sample():
    """Between the planned samples too (every 10 ms of the played motion): the kept
    contacts on the ground to 10 um, the CoM at least 20 mm inside their support polygon,
    torso, head and limbs off the ground, the other contacts not below it."""
    kin = Kinematics(DEFAULT)
    worst = np.inf
    for _, seg, q, p in dense(FORWARD):
        kin.set(p, q)
        for kind in seg.kept:
            for side in DEFAULT.sides:
                z = kin.dyn.frame_position(f"{side}_{FRAME[kind]}")[2]
                assert z == pytest.approx(GROUND_Z[kind], abs=1e-5), (seg.end, kind)
        worst = min(worst, kin.margin(seg.kept))
        base = kin.dyn.frame_position("torso") + np.array([0.0, 0.0, G.wheel_radius])
        poses = body_poses(TREE, dict(zip(ACTUATED, q, strict=True)),
                           axis_rotation((0.0, 1.0, 0.0), p), base)
        assert min(lowest_points(TREE, poses, ("body",)).values()) > 0.005, seg.end
        for kind in (KNEE, WRIST):
            assert kin.lift(kind) > -1e-3
    assert worst >= MotionConfig().min_margin_m
    # The margin logged in the plan is the one found here.
    assert min(seg.margin_m.min() for seg in FORWARD.segments) == pytest.approx(worst, abs=2e-3)


def test_keyframes_hold_by_an_independent_forward_kinematics():
    """Each keyframe's posture through `tests/reference_fk.py`: the contacts touching on
    the ground (sampled surfaces), the rest of the body off it, the CoM over the
    support of the contacts kept on either side of the keyframe."""
    segments = FORWARD.segments
    keyframes = [(segments[0].q_rad[0], segments[0].torso_pitch_rad[0], segments[0].kept)]
    keyframes += [(a.q_rad[-1], a.torso_pitch_rad[-1], b.kept)
                  for a, b in zip(segments, (*segments[1:], segments[-1]), strict=True)]
    shape_of = {WHEEL: "wheel", KNEE: "knee", WRIST: "wrist_wheel"}
    for q, p, kept in keyframes:
        T = world_transforms(TREE, dict(zip(ACTUATED, q, strict=True)), pose(pitch(p)))
        axle = np.mean([origin(T, f"{s}_wheel") for s in DEFAULT.sides], axis=0)
        shift = pose(position=np.array([0.0, 0.0, G.wheel_radius]) - axle)
        T = {name: shift @ Tb for name, Tb in T.items()}
        low = lowest(TREE, T)
        for kind in kept:
            for side in DEFAULT.sides:
                assert low[f"{side}_{shape_of[kind]}"][0] == pytest.approx(0.0, abs=2e-3)
        assert min(z for z, role in low.values() if role == "body") > 0.005
        com, _ = com_and_mass(TREE, T, skip=[f"{s}_wheel" for s in DEFAULT.sides])
        x = [origin(T, f"{s}_{FRAME[k]}")[0] for k in kept for s in DEFAULT.sides]
        margin = MotionConfig().min_margin_m
        assert min(x) + margin <= com[0] <= max(x) - margin


def test_the_plan_runs_from_the_crawling_to_the_kneeling_posture_resting_at_keyframes():
    _, q0, dq0, _, p0 = FORWARD.sample(0.0)
    np.testing.assert_allclose(q0[BODY_JOINTS], CRAWL[BODY_JOINTS], atol=1e-9)
    assert p0 == pytest.approx(pi / 2)
    _, q1, _, _, p1 = FORWARD.sample(FORWARD.duration_s)
    np.testing.assert_allclose(q1[BODY_JOINTS], np.asarray(KNEEL.q_rad)[BODY_JOINTS],
                               atol=1e-9)
    assert p1 == pytest.approx(KNEEL.torso_pitch_rad)
    assert [s.end for s in FORWARD.segments] == [k.name for k in CRAWL_TO_KNEEL[1:]]
    t = 0.0
    for seg in FORWARD.segments:
        t += seg.duration_s
        assert np.abs(FORWARD.sample(t - 1e-9)[2]).max() < 1e-6  # at rest
    assert np.abs(dq0).max() == 0.0
    # Contacts made and broken as in Figure 10: knees down, then hands up.
    assert [s.kept for s in FORWARD.segments] == [
        (WHEEL, WRIST), (WHEEL, KNEE, WRIST), (WHEEL, KNEE), (WHEEL, KNEE)]


def test_the_wheels_turn_against_the_calves_so_the_axle_stays():
    """Encoder plus calf pitch, the wheel's absolute angle, is constant along the plan."""
    hip, knee = INDEX["left_hip_pitch"], INDEX["left_knee"]
    for _, _, q, p in dense(FORWARD, 0.1):
        for w in WHEELS:
            assert q[w] + p + q[hip] + q[knee] == pytest.approx(0.0, abs=1e-9)


def test_kneel_to_crawl_is_crawl_to_kneel_backwards():
    T = FORWARD.duration_s
    assert BACKWARD.duration_s == pytest.approx(T)
    for t in np.linspace(0.0, T, 23):
        _, qf, dqf, tauf, pf = FORWARD.sample(float(t))
        _, qb, dqb, taub, pb = BACKWARD.sample(float(T - t))
        np.testing.assert_allclose(qb, qf, atol=1e-9)
        np.testing.assert_allclose(dqb, -dqf, atol=1e-9)
        np.testing.assert_allclose(taub, tauf, atol=1e-9)
        assert pb == pytest.approx(pf)


def test_segments_evaluate_the_cubic_spline_of_their_samples():
    """The hand-written evaluation is SciPy's not-a-knot spline, knots and ends included."""
    for seg in FORWARD.segments:
        q, tau = CubicSpline(seg.s, seg.q_rad, axis=0), CubicSpline(seg.s, seg.tau_ff_nm, axis=0)
        pitch_ = CubicSpline(seg.s, seg.torso_pitch_rad)
        for s in np.concatenate((np.linspace(0.0, 1.0, 41), seg.s)):
            qs, dqs, taus, ps = seg.at(float(s))
            np.testing.assert_allclose(qs, q(s), rtol=0, atol=1e-12)
            np.testing.assert_allclose(dqs, q(s, 1), rtol=0, atol=1e-10)
            np.testing.assert_allclose(taus, tau(s), rtol=0, atol=1e-10)
            assert ps == pytest.approx(float(pitch_(s)), abs=1e-12)


def test_a_table_asking_the_impossible_is_refused():
    table = list(CRAWL_TO_KNEEL)
    # Hands up with the CoM 5 mm short of the knee pads: too little support left.
    edge = stable_region(DEFAULT)[1] - 0.005
    table[2], table[3] = (replace(k, com_x_m=edge) for k in table[2:4])
    with pytest.raises(Unreachable, match=r"'hands_up': at s = 0\.00 the CoM is 5 mm inside"):
        plan(tuple(table), DEFAULT)
    # Sitting back with the CoM over the axle: the knees cannot fold that far.
    table = list(CRAWL_TO_KNEEL)
    table[2] = replace(table[2], com_x_m=0.1)
    with pytest.raises(Unreachable, match="keyframe 'sit_back': targets missed"):
        plan(tuple(table), DEFAULT)


# -- closed loop ------------------------------------------------------------------------


def touching(tel: dict[str, np.ndarray], kind: str) -> np.ndarray:
    """Cycles with both feet of a contact kind on the ground (truth)."""
    names = {WHEEL: "wheel", KNEE: "knee", WRIST: "wrist_wheel"}
    return np.all([tel[f"foot_{s}_{names[kind]}_z_m"] < FOOT_CONTACT_Z_M
                   for s in DEFAULT.sides], axis=0)


def assert_played_as_planned(tel: dict[str, np.ndarray], player: MotionPlayer) -> None:
    """Support margin >= 20 mm throughout (truth); every 10 ms, the contacts the plan
    keeps on the ground and the others off it wherever the plan has them 10 mm up or
    more (contacts being made or broken may touch near their segment's end); the
    logged estimate of the margin right."""
    every = np.arange(0, len(tel["time_s"]), 10)
    margins = support_margins(tel, every)
    assert margins.min() >= MotionConfig().min_margin_m
    assert player.margin_min_m == pytest.approx(margins.min(), abs=0.005)
    assert tel["contacts_body"].max() == 0 and tel["contacts_floor_hit"].max() == 0
    kin = Kinematics(DEFAULT)
    down = {kind: touching(tel, kind) for kind in (WHEEL, KNEE, WRIST)}
    for i in range(0, len(tel["time_s"]), 10):
        k, q, _, _, p = player.plan.sample(float(tel["time_s"][i]))
        seg = player.plan.segments[k]
        kin.set(p, q)
        for kind in (KNEE, WRIST):
            if kind in seg.kept:
                assert down[kind][i], (seg.end, kind, tel["time_s"][i])
            elif kin.lift(kind) > 0.01:
                assert not down[kind][i], (seg.end, kind, tel["time_s"][i])
        assert down[WHEEL][i]
    assert player.done


def test_crawl_to_kneel_in_closed_loop(tmp_path):
    player = {}

    def make(estimator):
        player["p"] = MotionPlayer(FORWARD, estimator)
        return player["p"]

    tel, ctl, _ = one_controller_loop(tmp_path, {}, CRAWL, pi / 2, make, Mode.CRAWL_TO_KNEEL,
                              FORWARD.duration_s + 0.5)
    assert_played_as_planned(tel, ctl)
    p_min, p_max = stable_region(DEFAULT)
    assert p_min + 0.02 <= tel["com_x_m"][-1] <= p_max - 0.02
    assert touching(tel, KNEE)[-1] and touching(tel, WHEEL)[-1] and not touching(tel, WRIST)[-1]
    # The axle stayed where it was: the wheels rolled as planned, not at all.
    assert np.abs(tel["axle_x_m"] - tel["axle_x_m"][0]).max() < 0.005
    messages = [e.message for e in ctl.events]
    assert any("reached 'hands_up'" in m for m in messages)
    every = np.arange(0, len(tel["time_s"]), 10)
    plot_support_margin(tel["time_s"], tel["time_s"][every], support_margins(tel, every),
                        tmp_path / "margin.png", "crawl_to_kneel")
    assert (tmp_path / "margin.png").stat().st_size > 10_000


def test_kneel_to_crawl_in_closed_loop(tmp_path):
    tel, ctl, _ = one_controller_loop(tmp_path, {}, np.asarray(KNEEL.q_rad), KNEEL.torso_pitch_rad,
                              lambda est: MotionPlayer(BACKWARD, est), Mode.KNEEL_TO_CRAWL,
                              BACKWARD.duration_s + 0.5)
    assert_played_as_planned(tel, ctl)
    for i in BODY_JOINTS:
        assert tel[f"q_{ACTUATED[i]}"][-1] == pytest.approx(CRAWL[i], abs=0.01)
    assert tel["torso_pitch_rad"][-1] == pytest.approx(pi / 2, abs=0.01)
    assert touching(tel, WRIST)[-1] and not touching(tel, KNEE)[-1]


# -- the supervisor's hand-over ------------------------------------------------------


def test_kneel_to_crawl_scenario_hands_over_to_crawling(tmp_path):
    result = run_scenario(load_scenario("kneel_to_crawl"), tmp_path, plots=False)
    m = result.metrics
    assert [c["name"] for c in m["expectations"] if not c["ok"]] == []
    assert [x["mode"] for x in m["modes"]] == ["kneel", "kneel_to_crawl", "crawl"]
    assert m["static_support_margin_min_m"] >= MotionConfig().min_margin_m
    assert m["motion_time_s"] == pytest.approx(BACKWARD.duration_s, abs=0.01)
