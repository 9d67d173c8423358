"""Tunnel metrics on synthetic telemetry, and the geom probes they are computed from."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.control.posture import initial_posture
from wheelleg.eval.tunnel_metrics import tunnel_metrics
from wheelleg.models.crawl_kinematics import crawl_posture, leg_reach
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.params import DEFAULT
from wheelleg.robot.shapes import GEOM_ROW
from wheelleg.scenarios.schema import Scenario, Sensors
from wheelleg.sim.probes import RobotGeoms
from wheelleg.sim.reach import probe_columns
from wheelleg.sim.simulation import Simulation

G = DEFAULT.geometry


def scenario(**world) -> Scenario:
    return Scenario.model_validate({"description": "test", "duration_s": 10.0,
                                    "robot": {"initial": {"mode": "crawl"}}, "world": world})


STRAIGHT_TUNNEL = {"start": {"x_m": 2.0}, "clearance_m": 0.5, "width_m": 0.8,
                   "segments": [{"straight_m": 3.0}]}
STRAIGHT = Scenario.model_validate({
    "description": "test", "duration_s": 10.0, "world": {"tunnels": [STRAIGHT_TUNNEL]},
    "robot": {"initial": {"mode": "crawl", "y_m": 0.3}}})
"""A straight tunnel entered from 0.3 m off its centreline: the lateral error means
something."""
LENGTH_M = 1.4
"""Length of the synthetic robot [m]: its front is 0.9 m ahead of its CoM."""


def telemetry(x_com: np.ndarray, y_com: np.ndarray, top: np.ndarray,
              contact: np.ndarray) -> dict[str, np.ndarray]:
    """A robot moving along x through the STRAIGHT tunnel (entrance x = 2, exit x = 5)."""
    t = np.arange(len(x_com)) * 0.01
    return {"time_s": t, "com_world_x_m": x_com, "com_world_y_m": y_com,
            "robot_top_z_m": top, "contacts_tunnel": contact.astype(float),
            "tunnel0_entered_m": x_com + 0.9 - 2.0,
            "tunnel0_exited_m": x_com + 0.9 - LENGTH_M - 5.0}


def test_a_clean_pass_through_a_straight_tunnel():
    x = np.linspace(0.0, 7.0, 701)  # 1 m/s
    y = np.where((x > 2.0) & (x < 5.0), 0.03 * np.sin(x), 0.3)  # wide only outside
    top = 0.39 + 0.01 * (x > 3.0) * (x < 3.5)
    m = tunnel_metrics(telemetry(x, y, top, np.zeros_like(x)), STRAIGHT)
    assert m["passed"] is True and m["tunnel_contacts"] == 0
    assert m["min_clearance_m"] == pytest.approx(0.5 - 0.40)
    assert m["lateral_error_max_m"] == pytest.approx(0.03 * np.abs(np.sin(x[(x > 2) & (x < 5)]))
                                                     .max())
    # Front in at CoM x = 1.1, all out at CoM x = 5.5: 4.4 m at 1 m/s.
    assert m["time_s"] == pytest.approx(4.4, abs=0.02)


def test_contact_episodes_and_a_robot_that_never_gets_out():
    x = np.linspace(0.0, 4.0, 401)
    contact = ((x > 2.5) & (x < 2.6)) | ((x > 3.0) & (x < 3.2))
    m = tunnel_metrics(telemetry(x, np.zeros_like(x), np.full_like(x, 0.45), contact), STRAIGHT)
    assert m["tunnel_contacts"] == 2
    assert m["passed"] is False and m["time_s"] is None
    assert m["min_clearance_m"] == pytest.approx(0.05)


def test_the_ceiling_counts_only_while_under_it():
    # Standing tall before the entrance, then crawling low through.
    x = np.linspace(0.0, 7.0, 701)
    top = np.where(x + 0.9 < 2.0, 1.0, 0.40)
    m = tunnel_metrics(telemetry(x, np.zeros_like(x), top, np.zeros_like(x)), STRAIGHT)
    assert m["min_clearance_m"] == pytest.approx(0.10)


def test_no_lateral_error_where_nothing_can_make_one():
    """Straight tunnel, the robot starting on its centreline, perfect sensors, no push:
    the lateral error is zero by symmetry (1e-13 of rounding), reported as null."""
    x = np.linspace(0.0, 7.0, 701)
    tel = telemetry(x, np.full_like(x, 1e-13), np.full_like(x, 0.4), np.zeros_like(x))
    noisy = scenario(tunnels=[STRAIGHT_TUNNEL])  # the real parts, by default
    symmetric = noisy.model_copy(update={"sensors": Sensors(model="ideal")})
    assert tunnel_metrics(tel, symmetric)["lateral_error_max_m"] is None
    # Any noise, or a start off the centreline, or a curve, and it is measured.
    assert tunnel_metrics(tel, noisy)["lateral_error_max_m"] == pytest.approx(1e-13)
    assert tunnel_metrics(tel, STRAIGHT)["lateral_error_max_m"] == pytest.approx(1e-13)


def test_a_contact_rubbing_along_a_wall_is_one_episode():
    x = np.linspace(0.0, 7.0, 701)  # 10 ms rows
    rub = (x > 3.0) & (x < 4.0) & (np.arange(x.size) % 3 == 0)  # on and off for 1 s
    m = tunnel_metrics(telemetry(x, np.zeros_like(x), np.full_like(x, 0.4), rub), STRAIGHT)
    assert rub.sum() > 30 and m["tunnel_contacts"] == 1


# --- the probes --------------------------------------------------------------------------


def test_probes_find_the_crawling_robots_top_front_and_back():
    """The crawling robot placed 1 m before a tunnel entrance, then moved past its exit."""
    tunnel = {"start": {"x_m": 1.5, "y_m": 0.0, "yaw_deg": 90.0}, "clearance_m": 0.6,
              "width_m": 0.8, "segments": [{"straight_m": 1.0}]}
    sc = scenario(tunnels=[tunnel])
    sim = Simulation(sc)
    H = 0.35
    q, pitch = initial_posture("crawl", Dynamics(), None, H)
    geoms = RobotGeoms(sim.model)
    assert geoms.n == 17  # torso, neck, head; 4 per leg, 3 per arm
    xpos, xmat = np.zeros((2, sim.model.ngeom, 3)), np.zeros((2, sim.model.ngeom, 9))
    # Heading +y along the tunnel, the torso origin 1 m short of the entrance ...
    sim.place(q, pitch, x_m=1.5, y_m=-1.0, yaw_rad=np.pi / 2)
    xpos[0], xmat[0] = sim.data.geom_xpos, sim.data.geom_xmat
    # ... then 2.2 m further on, 1.2 m past the exit.
    sim.place(q, pitch, x_m=1.5, y_m=1.2, yaw_rad=np.pi / 2)
    xpos[1], xmat[1] = sim.data.geom_xpos, sim.data.geom_xmat
    rows = geoms.poses(xpos, xmat)
    assert rows.shape == (2, geoms.n, GEOM_ROW)
    cols = probe_columns(geoms, rows, sc.world.tunnels)
    # The top of the torso box is H + thickness / 2 (the wheels pressed in by a hair).
    np.testing.assert_allclose(cols["robot_top_z_m"], H + G.torso_thickness / 2, atol=2e-3)
    # The head is the front: its top sphere reaches upper_body ahead of the hips.
    front = G.upper_body
    assert cols["tunnel0_entered_m"][0] == pytest.approx(front - 1.0, abs=2e-3)
    # The drive wheels' rims are the back: L_leg (20) and a wheel radius behind the hips.
    p = crawl_posture(H)
    back = leg_reach(p.beta2_rad, -p.beta2_rad) + G.wheel_radius
    assert cols["tunnel0_exited_m"][1] == pytest.approx(1.2 - 1.0 - back, abs=2e-3)
