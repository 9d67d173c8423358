"""The 3-link body model (5)-(6): it reproduces the full tree's body CoM and inertias
about the wheel-axis frame, computed here by an independent forward kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from reference_fk import com_and_mass, inertia_about_line, origin, pitch, pose, world_transforms
from wheelleg.models.three_link import ThreeLinkModel
from wheelleg.robot.params import DEFAULT
from wheelleg.robot.tree import build_tree

TREE = build_tree(DEFAULT)
MODEL = ThreeLinkModel.from_params(DEFAULT)
WHEELS = [f"{s}_wheel" for s in DEFAULT.sides]
ARM_JOINTS = ("shoulder_pitch", "shoulder_roll", "elbow")

# (hip pitch, knee, beta4) [rad]: standing, a squat, leaning, kneeling.
POSTURES = [(0.0, 0.0, np.pi / 2), (-0.9, 1.8, 1.2), (-0.3, 0.6, 1.3),
            (0.4, 2.3, -0.28), (-1.2, 0.2, 2.0)]


def tree_in_posture(hip: float, knee: float, beta4: float):
    """The full tree with the torso pitched so that the calf makes beta4 with the ground;
    arms in `arm_stand`. Returns transforms and the axle midpoint."""
    q = {f"{s}_{j}": a for s in DEFAULT.sides
         for j, a in zip(ARM_JOINTS, DEFAULT.posture.arm_stand, strict=True)}
    q |= {f"{s}_hip_pitch": hip for s in DEFAULT.sides} | {f"{s}_knee": knee
                                                         for s in DEFAULT.sides}
    torso_pitch = np.pi / 2 - beta4 - knee - hip
    T = world_transforms(TREE, q, pose(pitch(torso_pitch)))
    axle = np.mean([origin(T, w) for w in WHEELS], axis=0)
    return T, axle


@pytest.mark.parametrize(("hip", "knee", "beta4"), POSTURES)
def test_com_matches_the_full_tree(hip, knee, beta4):
    T, axle = tree_in_posture(hip, knee, beta4)
    com, mass = com_and_mass(TREE, T, skip=WHEELS)
    assert mass == pytest.approx(DEFAULT.masses.body_kg)
    assert MODEL.mass_kg == pytest.approx(DEFAULT.masses.body_kg)
    rel = com - axle
    assert rel[1] == pytest.approx(0.0, abs=1e-12)
    assert MODEL.com(np.array([0.0, hip, knee, beta4])) == pytest.approx(rel[[0, 2]], abs=1e-12)


@pytest.mark.parametrize(("hip", "knee", "beta4"), POSTURES)
def test_inertias_match_the_full_tree(hip, knee, beta4):
    T, axle = tree_in_posture(hip, knee, beta4)
    i_theta, i_gamma = MODEL.inertia(np.array([0.0, hip, knee, beta4]))
    assert i_theta == pytest.approx(
        inertia_about_line(TREE, T, axle, np.array([0.0, 1.0, 0.0]), WHEELS), rel=1e-12)
    assert i_gamma == pytest.approx(
        inertia_about_line(TREE, T, axle, np.array([0.0, 0.0, 1.0]), WHEELS), rel=1e-12)


@pytest.mark.parametrize(("hip", "knee", "beta4"), POSTURES)
def test_joint_positions_and_torso_placement_match_the_tree(hip, knee, beta4):
    T, axle = tree_in_posture(hip, knee, beta4)
    beta = np.array([0.0, hip, knee, beta4])
    axle_m, knee_m, hip_m = MODEL.joint_positions(beta)
    assert axle_m == pytest.approx([0.0, 0.0])
    for side in DEFAULT.sides:
        assert (origin(T, f"{side}_calf") - axle)[[0, 2]] == pytest.approx(knee_m)
        assert (origin(T, f"{side}_thigh") - axle)[[0, 2]] == pytest.approx(hip_m)
    R, p = MODEL.torso_placement(beta)
    assert pytest.approx(T["torso"][:3, :3]) == R
    assert p == pytest.approx(origin(T, "torso") - axle)


@pytest.mark.parametrize(("hip", "knee", "beta4"), POSTURES)
def test_jacobian_matches_finite_differences(hip, knee, beta4):
    beta = np.array([0.0, hip, knee, beta4])
    eps = 1e-6
    numeric = np.column_stack([
        (MODEL.com(beta + eps * e) - MODEL.com(beta - eps * e)) / (2 * eps)
        for e in (np.array([0, 1.0, 0, 0]), np.array([0, 0, 1.0, 0]))])
    assert MODEL.com_jacobian(beta) == pytest.approx(numeric, abs=1e-8)


def test_standing_com_height_and_balance():
    # params.py: 0.735 m above the axle with straight legs.
    assert MODEL.com(np.array([0.0, 0.0, 0.0, np.pi / 2]))[1] == pytest.approx(0.735, abs=1e-3)
    for hip, knee in [(0.0, 0.0), (-0.5, 1.0), (-1.0, 2.0)]:
        beta4 = MODEL.balanced_calf_angle(hip, knee)
        x, z = MODEL.com(np.array([0.0, hip, knee, beta4]))
        assert x == pytest.approx(0.0, abs=1e-12)
        assert z > 0.4
    # Squatting lowers the CoM and the pitch inertia about the axle.
    straight = MODEL.inertia(np.array([0.0, 0.0, 0.0, MODEL.balanced_calf_angle(0.0, 0.0)]))
    squat = MODEL.inertia(np.array([0.0, -1.0, 2.0, MODEL.balanced_calf_angle(-1.0, 2.0)]))
    assert squat[0] < straight[0]


def test_hip_roll_is_refused():
    with pytest.raises(ValueError, match="hip roll"):
        MODEL.com(np.array([0.1, 0.0, 0.0, np.pi / 2]))
