"""Kneeling down from balanced standing (paper, Section 4.1, Figure 8): (22)-(27).

The model is the 3-link body of Figure 5b (`wheelleg.models.three_link`): calf, thigh
and an upper body that carries the arms in their balancing posture. The robot stops its
wheels and falls forward until the knee pads meet the ground; it then rests on the drive
wheels and the knee pads, and stays there if its CoM lies between the two contacts.
Coordinates and Sigma_w are those of `three_link`: beta4 is signed, pi/2 standing
upright and negative once kneeling, where the knee lies below the axle.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from math import asin, cos

import numpy as np
from scipy.optimize import minimize

from wheelleg.models.reachability import Unreachable
from wheelleg.models.three_link import (
    ThreeLinkModel,
    arm_stand_angles,
    body_poses,
    lowest_points,
)
from wheelleg.robot.joints import ACTUATED
from wheelleg.robot.params import DEFAULT, RobotParams
from wheelleg.robot.tree import RobotTree, build_tree

_CLEAR_OF_GROUND = ("body", "wrist_wheel")
"""Shape roles that must stay off the ground when kneeling: only the drive wheels and
the knee pads carry the robot, as the stable region (24) assumes."""

_STARTS_PER_JOINT = 4
"""SLSQP starts per joint, spread over its range (the problem has local optima)."""


def kneel_calf_angle(params: RobotParams = DEFAULT) -> float:
    """beta4 [rad] after kneeling: equation (22) for a knee with a pad.

    (22), beta4 = arcsin(R_w / L_2^leg), takes the knee joint itself to touch the ground.
    Our knee touches through a pad of radius r centred on its axis, so the knee axis
    rests r above the ground and the calf's angle to the ground is
    arcsin((R_w - r) / L_2^leg), which is (22) at r = 0. The knee is below the axle,
    so in `three_link`'s signed convention beta4 is minus that angle.
    """
    g = params.geometry
    return -asin((g.wheel_radius - g.knee_pad_radius) / g.calf)


def stable_region(params: RobotParams = DEFAULT) -> tuple[float, float]:
    """(p_min_x, p_max_x) [m] of (24) in Sigma_w: from the wheel contact, straight below
    the axle (x = 0), to the knee pad contact, straight below the knee axis
    (x = L_2^leg cos beta4)."""
    return 0.0, params.geometry.calf * cos(kneel_calf_angle(params))


@dataclass(frozen=True)
class KneelWeights:
    """Weights of the kneeling objective (26) [1]."""

    w_z: float = 1.0
    """Weight of the CoM height drop (impact on the knees)."""
    w_x: float = 1.0
    """Weight of the CoM forward travel (the risk of falling on)."""


def kneel_objective(model: ThreeLinkModel, beta: np.ndarray, initial_beta: np.ndarray,
                    weights: KneelWeights) -> float:
    """The kneeling cost [m] of (25)-(26), as minimised here.

    Over one fall, the average CoM velocity is its displacement over the fall time, so
    (25) becomes displacements (26). A forward fall lowers the CoM and moves it forward,
    and both should be small: we minimise w_z (P^_z - P_z) + w_x (P_x - P^_x), the height
    drop plus the forward travel, both positive. (26) as printed has w_x (P^_x - P_x),
    which would reward forward travel against the paper's own aim in (25). The cost is
    linear in the final CoM, so `initial_beta` shifts its value, not its minimiser.
    """
    start, end = model.com(initial_beta), model.com(beta)
    return float(weights.w_z * (start[1] - end[1]) + weights.w_x * (end[0] - start[0]))


@dataclass(frozen=True)
class KneelSolution:
    """The optimal kneeling posture of (27)."""

    hip_pitch_rad: float
    """Both hips' pitch [rad]."""
    knee_rad: float
    """Both knees [rad]."""
    calf_angle_rad: float
    """beta4 of (22), signed as in `three_link` [rad]."""
    torso_pitch_rad: float
    """Torso pitch, + forward [rad]."""
    beta: tuple[float, float, float, float]
    """[beta1, beta2, beta3, beta4] [rad]."""
    q_rad: tuple[float, ...]
    """The 14 actuated joints in `ACTUATED` order [rad]: legs as above, hip rolls and
    wheels zero, arms in `arm_stand`."""
    com_m: tuple[float, float]
    """Body CoM (x, z) in Sigma_w after kneeling [m]."""
    stable_region_m: tuple[float, float]
    """(p_min_x, p_max_x) of (24) [m]."""
    objective_m: float
    """Cost of `kneel_objective` [m]."""
    height_drop_m: float
    """CoM height lost from the initial posture [m]."""
    forward_travel_m: float
    """CoM forward travel from the initial posture [m]."""


def kneel_joint_angles(hip_pitch: float, knee: float,
                       params: RobotParams = DEFAULT) -> dict[str, float]:
    """Every joint [rad] by name for a kneeling posture: legs at `hip_pitch`, `knee`
    [rad], arms in `arm_stand`, the rest zero."""
    legs = {f"{side}_{name}": a for side in params.sides
            for name, a in (("hip_pitch", hip_pitch), ("knee", knee))}
    return arm_stand_angles(params) | legs


def ground_clearance(tree: RobotTree, model: ThreeLinkModel,
                     beta: np.ndarray) -> dict[str, float]:
    """Lowest height [m] above the ground of each shape that must stay off it, with the
    full `tree` placed in the model's posture `beta` (axle R_w above the ground)."""
    params = tree.params
    R, p = model.torso_placement(beta)
    p = p + np.array([0.0, 0.0, params.geometry.wheel_radius])
    poses = body_poses(tree, kneel_joint_angles(beta[1], beta[2], params), R, p)
    return lowest_points(tree, poses, _CLEAR_OF_GROUND)


def optimal_kneel_posture(params: RobotParams, initial_beta: np.ndarray,
                          weights: KneelWeights = KneelWeights(),
                          margin_m: float = 0.02) -> KneelSolution:
    """Solve (27): the kneeling hip pitch and knee [rad] that minimise `kneel_objective`
    from `initial_beta` subject to

    - the body CoM inside the stable region (24), `margin_m` [m] from either end;
    - Table 1's hip pitch and knee ranges;
    - (22): beta4 fixed at `kneel_calf_angle`, which leaves hip pitch and knee free;
    - every shape but the drive wheels and knee pads off the ground (the region assumes
      only those carry the robot).

    SLSQP from a grid of starts, the best feasible result kept. Raises `Unreachable`
    when no posture meets the constraints (a margin wider than the region, say).
    """
    model = ThreeLinkModel.from_params(params)
    tree = build_tree(params)
    initial_beta = np.asarray(initial_beta, dtype=float)
    beta4 = kneel_calf_angle(params)
    p_min, p_max = stable_region(params)
    bounds = [next(j.range_rad for j in params.joints if j.name == f"{params.sides[0]}_{n}")
              for n in ("hip_pitch", "knee")]

    def beta_of(x: np.ndarray) -> np.ndarray:
        return np.array([0.0, x[0], x[1], beta4])

    def cost_grad(x: np.ndarray) -> np.ndarray:
        J = model.com_jacobian(beta_of(x))
        return weights.w_x * J[0] - weights.w_z * J[1]

    def clearance(x: np.ndarray) -> np.ndarray:
        return np.array(list(ground_clearance(tree, model, beta_of(x)).values()))

    constraints = [
        {"type": "ineq", "fun": lambda x: model.com(beta_of(x))[0] - (p_min + margin_m),
         "jac": lambda x: model.com_jacobian(beta_of(x))[0]},
        {"type": "ineq", "fun": lambda x: (p_max - margin_m) - model.com(beta_of(x))[0],
         "jac": lambda x: -model.com_jacobian(beta_of(x))[0]},
        {"type": "ineq", "fun": clearance},
    ]
    best = None
    for x0 in np.stack(np.meshgrid(*(np.linspace(lo, hi, _STARTS_PER_JOINT + 2)[1:-1]
                                     for lo, hi in bounds)), -1).reshape(-1, 2):
        res = minimize(lambda x: kneel_objective(model, beta_of(x), initial_beta, weights),
                       x0, jac=cost_grad, method="SLSQP", bounds=bounds,
                       constraints=constraints, options={"ftol": 1e-10, "maxiter": 200})
        feasible = res.success and all(np.all(c["fun"](res.x) >= -1e-7) for c in constraints)
        if feasible and (best is None or res.fun < best.fun):
            best = res
    if best is None:
        raise Unreachable(f"no kneeling posture keeps the CoM within [{p_min + margin_m:.3f}, "
                          f"{p_max - margin_m:.3f}] m with the joints in range and the body "
                          "off the ground")
    hip, knee = best.x
    beta = beta_of(best.x)
    start, com = model.com(initial_beta), model.com(beta)
    q = kneel_joint_angles(hip, knee, params)
    return KneelSolution(
        hip_pitch_rad=float(hip), knee_rad=float(knee), calf_angle_rad=beta4,
        torso_pitch_rad=float(model.pitches(beta)[2]), beta=tuple(map(float, beta)),
        q_rad=tuple(float(q.get(name, 0.0)) for name in ACTUATED),
        com_m=(float(com[0]), float(com[1])), stable_region_m=(p_min, p_max),
        objective_m=float(best.fun), height_drop_m=float(start[1] - com[1]),
        forward_travel_m=float(com[0] - start[0]))


@lru_cache(maxsize=8)
def kneel_target(params: RobotParams) -> KneelSolution:
    """The optimal kneeling posture (27) of `params`, solved once per process (SLSQP
    from a grid of starts takes about a second). The start posture of (26) only shifts
    the objective, not its minimiser, so the upright, straight-legged one serves."""
    model = ThreeLinkModel.from_params(params)
    upright = np.array([0.0, 0.0, 0.0, model.balanced_calf_angle(0.0, 0.0)])
    return optimal_kneel_posture(params, upright)
