"""The kneeling model (22)-(27): the stable region is the span between the wheel and
knee-pad contacts of the real tree, and the optimal posture meets every constraint and
beats the alternatives on the objective."""

from __future__ import annotations

from dataclasses import replace
from math import asin

import numpy as np
import pytest

from reference_fk import com_and_mass, lowest, lowest_point, origin, pitch, pose, world_transforms
from wheelleg.models.crawl_kinematics import Unreachable
from wheelleg.models.kneel import (
    KneelSolution,
    KneelWeights,
    kneel_calf_angle,
    kneel_objective,
    optimal_kneel_posture,
    stable_region,
)
from wheelleg.models.three_link import ThreeLinkModel
from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.params import DEFAULT
from wheelleg.robot.tree import build_tree

G = DEFAULT.geometry
TREE = build_tree(DEFAULT)
MODEL = ThreeLinkModel.from_params(DEFAULT)
WHEELS = [f"{s}_wheel" for s in DEFAULT.sides]
MARGIN = 0.02
STAND = np.array([0.0, -0.3, 0.6, MODEL.balanced_calf_angle(-0.3, 0.6)])
"""Balanced standing, knees slightly bent."""
SOLUTION = optimal_kneel_posture(DEFAULT, STAND, KneelWeights(), MARGIN)


def ranges(joint: str) -> tuple[float, float]:
    return next(j.range_rad for j in DEFAULT.joints if j.name == f"left_{joint}")


def kneeling_tree(sol: KneelSolution):
    """The full tree in the solution's joint angles, the torso pitched so that the calf
    makes the solution's beta4, the axle midpoint R_w above the ground at x = 0."""
    q = dict(zip(ACTUATED, sol.q_rad, strict=True))
    torso_pitch = np.pi / 2 - sol.calf_angle_rad - sol.knee_rad - sol.hip_pitch_rad
    T = world_transforms(TREE, q, pose(pitch(torso_pitch)))
    axle = np.mean([origin(T, w) for w in WHEELS], axis=0)
    shift = pose(position=np.array([0.0, 0.0, G.wheel_radius]) - axle)
    return {name: shift @ Tb for name, Tb in T.items()}


def test_calf_angle_is_22_with_the_pad():
    assert kneel_calf_angle() == pytest.approx(-asin((G.wheel_radius - G.knee_pad_radius)
                                                     / G.calf))
    bare = replace(DEFAULT, geometry=replace(G, knee_pad_radius=0.0))
    assert kneel_calf_angle(bare) == pytest.approx(-asin(G.wheel_radius / G.calf))


def test_stable_region_spans_the_wheel_and_knee_contacts():
    T = kneeling_tree(SOLUTION)
    p_min, p_max = stable_region()
    assert SOLUTION.stable_region_m == (p_min, p_max)
    for side in DEFAULT.sides:
        wheel = lowest_point(TREE, T, f"{side}_wheel")
        knee = lowest_point(TREE, T, f"{side}_knee")
        assert wheel[2] == pytest.approx(0.0, abs=1e-6)
        assert knee[2] == pytest.approx(0.0, abs=1e-5)  # the pad rests on the ground
        # Lowest of sampled surfaces: within a sample spacing of the contact.
        assert wheel[0] == pytest.approx(p_min, abs=2e-4)
        assert knee[0] == pytest.approx(p_max, abs=2e-3)
        assert origin(T, f"{side}_calf")[0] == pytest.approx(p_max, abs=1e-12)


def test_optimum_meets_every_constraint():
    T = kneeling_tree(SOLUTION)
    com, _ = com_and_mass(TREE, T, skip=WHEELS)
    assert SOLUTION.com_m == pytest.approx((com[0], com[2] - G.wheel_radius), abs=1e-9)
    p_min, p_max = stable_region()
    assert p_min + MARGIN - 1e-7 <= com[0] <= p_max - MARGIN + 1e-7
    for joint, angle in (("hip_pitch", SOLUTION.hip_pitch_rad), ("knee", SOLUTION.knee_rad)):
        lo, hi = ranges(joint)
        assert lo - 1e-9 <= angle <= hi + 1e-9, joint
    assert SOLUTION.calf_angle_rad == pytest.approx(kneel_calf_angle())
    for name, (z, role) in lowest(TREE, T).items():
        if role not in ("wheel", "knee"):
            assert z > 0.0, name


def test_objective_is_height_drop_plus_forward_travel():
    start = MODEL.com(STAND)
    assert SOLUTION.height_drop_m == pytest.approx(start[1] - SOLUTION.com_m[1])
    assert SOLUTION.forward_travel_m == pytest.approx(SOLUTION.com_m[0] - start[0])
    assert SOLUTION.height_drop_m > 0 and SOLUTION.forward_travel_m > 0
    assert SOLUTION.objective_m == pytest.approx(
        SOLUTION.height_drop_m + SOLUTION.forward_travel_m)


def _objective(hip: float, knee: float) -> float:
    return kneel_objective(MODEL, np.array([0.0, hip, knee, kneel_calf_angle()]), STAND,
                           KneelWeights())


def test_beats_every_kneeling_posture_with_the_torso_upright():
    """The naive kneel keeps the torso upright (hip = thigh pitch); even its best knee
    angle inside the stable region loses."""
    beta4 = kneel_calf_angle()
    p_min, p_max = stable_region()
    upright = []
    for knee in np.linspace(*ranges("knee"), 1001):
        hip = (np.pi / 2 - beta4) - knee  # the thigh's pitch: the torso's is then zero
        beta = np.array([0.0, hip, knee, beta4])
        assert MODEL.pitches(beta)[2] == pytest.approx(0.0, abs=1e-12)
        lo, hi = ranges("hip_pitch")
        if lo <= hip <= hi and p_min + MARGIN <= MODEL.com(beta)[0] <= p_max - MARGIN:
            upright.append(_objective(hip, knee))
    assert upright  # the naive posture is feasible
    assert SOLUTION.objective_m < min(upright) - 0.01


def test_no_posture_on_a_grid_does_better():
    p_min, p_max = stable_region()
    best = np.inf
    for hip in np.linspace(*ranges("hip_pitch"), 121):
        for knee in np.linspace(*ranges("knee"), 121):
            beta = np.array([0.0, hip, knee, kneel_calf_angle()])
            x = MODEL.com(beta)[0]
            hip_z = MODEL.joint_positions(beta)[2][1]
            if p_min + MARGIN <= x <= p_max - MARGIN and hip_z > 0:
                best = min(best, _objective(hip, knee))
    assert SOLUTION.objective_m <= best + 1e-9


def test_weights_trade_height_for_travel():
    travel_first = optimal_kneel_posture(DEFAULT, STAND, KneelWeights(w_z=1.0, w_x=5.0))
    height_first = optimal_kneel_posture(DEFAULT, STAND, KneelWeights(w_z=1.0, w_x=0.1))
    assert travel_first.forward_travel_m < SOLUTION.forward_travel_m
    assert SOLUTION.forward_travel_m < height_first.forward_travel_m
    assert height_first.height_drop_m < SOLUTION.height_drop_m
    # With no weight on travel, the CoM goes as far forward as the margin lets it.
    height_only = optimal_kneel_posture(DEFAULT, STAND, KneelWeights(w_z=1.0, w_x=0.0))
    assert height_only.com_m[0] == pytest.approx(stable_region()[1] - MARGIN, abs=1e-6)


def test_margin_wider_than_the_region_is_refused():
    with pytest.raises(Unreachable, match="no kneeling posture"):
        optimal_kneel_posture(DEFAULT, STAND, margin_m=0.2)
