"""The ground truth evaluation reads (`sim.truth`): checked against the same quantities
computed here from the simulator's own state, in a world with a tunnel and far-away
obstacles (the tunnel's boxes have mass: the robot's CoM must not see them)."""

from __future__ import annotations

import numpy as np

from closed_loop import closed_loop
from wheelleg.loop import RunLoop
from wheelleg.robot.tree import ROOT
from wheelleg.scenarios.schema import Scenario

WORLD = {
    "tunnels": [{"start": {"x_m": 0.6}, "clearance_m": 1.2, "width_m": 1.0,
                 "segments": [{"straight_m": 2.0}]}],
    "boxes": [{"pos_m": [40.0, -30.0, 1.0], "size_m": [4.0, 4.0, 2.0]},
              {"pos_m": [-25.0, 60.0, 0.5], "size_m": [1.0, 8.0, 1.0]}],
}


def independent_com(loop: RunLoop) -> np.ndarray:
    """The body CoM (the robot's bodies less its drive wheels) in the world and its x
    and z in Sigma_w [m], (5,), from the bodies' masses and centres."""
    sim = loop.robot
    m, d = sim.model, sim.data
    root = m.body(ROOT).id
    wheels = [m.body(f"{s}_wheel").id for s in sim.params.sides]
    body = [i for i in range(m.nbody) if m.body_rootid[i] == root and i not in wheels]
    mass = m.body_mass[body]
    com = (mass[:, None] * d.xipos[body]).sum(0) / mass.sum()
    left, right = d.xpos[wheels[0]], d.xpos[wheels[1]]
    yaw = np.arctan2(-(left - right)[0], (left - right)[1])
    rel = com - 0.5 * (left + right)
    return np.array([*com, np.cos(yaw) * rel[0] + np.sin(yaw) * rel[1], rel[2]])


def test_the_truth_com_is_the_robots_own_in_a_world_of_heavy_obstacles(tmp_path):
    """Balancing into a tunnel, two boxes far away: the truth columns of the
    body CoM, in the world and in Sigma_w, are the mass-weighted mean of the robot's
    body centres (less the drive wheels), to a micrometre."""
    scenario = Scenario.model_validate({
        "description": "heavy world", "duration_s": 1.5, "world": WORLD,
        "robot": {"initial": {"mode": "balance", "pose": "stand"}},
        "operator": {"timeline": [{"t_s": 0.2, "v_mps": 0.5, "ramp_s": 0.5}]}})
    expected: list[np.ndarray] = []
    loop, tel = closed_loop(scenario, telemetry=tmp_path / "telemetry.parquet",
                            after_command=(lambda lp: expected.append(independent_com(lp)),))
    got = np.column_stack([tel[k] for k in ("com_world_x_m", "com_world_y_m", "com_world_z_m",
                                            "com_x_m", "com_height_m")])
    np.testing.assert_allclose(got, np.array(expected), atol=1e-6, rtol=0)
    # The tunnel's boxes weigh (369 kg here): a CoM over every body's mass, as the
    # telemetry had it, would shrink every lever about the axle by 6 %.
    m = loop.robot.model
    assert m.body_mass.sum() - m.body_subtreemass[m.body(ROOT).id] > 300.0
    assert tel["com_height_m"].min() > 0.6  # balancing upright throughout
    assert tel["axle_x_m"][-1] > 0.2  # and driving into the tunnel


def test_the_state_now_is_the_telemetry_row_of_its_cycle(tmp_path):
    """`Truth.now()`, called once a cycle, gives what the telemetry's columns give for
    that cycle's row (to 1e-9: its rates divide rounding by the 1 ms cycle), contacts
    with a tunnel too, and the heading unwrapped as it turns through 180 degrees."""
    scenario = Scenario.model_validate({
        "description": "into a narrow tunnel", "duration_s": 1.2,
        "world": {"tunnels": [{"start": {"x_m": -0.35, "yaw_deg": 175.0}, "clearance_m": 1.2,
                               "width_m": 0.45, "segments": [{"straight_m": 2.0}]}]},
        "robot": {"initial": {"mode": "balance", "pose": "stand", "yaw_deg": 175.0}},
        "operator": {"timeline": [{"t_s": 0.1, "v_mps": 0.8, "ramp_s": 0.3},
                                  {"t_s": 0.3, "yaw_rate_radps": 1.0, "ramp_s": 0.2}]}})
    rows: list[dict[str, float]] = []
    truth = {}

    def now(lp: RunLoop) -> None:
        if not truth:
            truth["t"] = lp.robot.truth()
        rows.append(truth["t"].now())

    _, tel = closed_loop(scenario, telemetry=tmp_path / "telemetry.parquet",
                         after_command=(now,))
    keys = set(rows[0])
    assert {"time_s", "com_height_m", "theta_rad", "v_mps", "yaw_rate_radps", "base_z_m",
            "com_world_x_m", "torso_pitch_rad", "contacts_floor_hit", "contacts_tunnel"} <= keys
    assert not keys & {"q_left_knee", "knee_force_n", "robot_top_z_m", "foot_left_wheel_z_m"}
    for key in keys:
        np.testing.assert_allclose([r[key] for r in rows], tel[key], atol=1e-9, rtol=0,
                                   err_msg=key)
    assert tel["contacts_tunnel"].max() > 0  # the tunnel's wall was touched
    assert tel["yaw_w_rad"].max() > np.pi > tel["torso_yaw_rad"].max()
    assert np.abs(tel["yaw_rate_radps"]).max() > 0.5 and tel["v_mps"].max() > 0.5
