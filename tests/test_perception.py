"""Perception: the head rangefinder's readings (noise, range, rate) in the simulation,
and the ceiling ahead estimated from those readings alone (`control/ceiling.py`)."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from closed_loop import closed_loop
from wheelleg.control.ceiling import CeilingMap
from wheelleg.control.posture import DEFAULT_COM_HEIGHT_M, balanced_stance
from wheelleg.control.types import Observation, RangeScan
from wheelleg.loop import RunLoop
from wheelleg.robot.dynamics import Dynamics
from wheelleg.robot.rangefinders import URG_04LX, head_rangefinder
from wheelleg.robot.rotations import pitch_quat
from wheelleg.scenarios.schema import Scenario

HEAD = {"rangefinders": [{"part": "urg_04lx"}]}


def tunnel_scenario(mode: str, clearance_m: float, start_x_m: float, **robot) -> Scenario:
    return Scenario.model_validate({
        "description": "test", "duration_s": 2.0, "sensors": HEAD,
        "world": {"tunnels": [{"start": {"x_m": start_x_m}, "clearance_m": clearance_m,
                               "width_m": 0.8, "segments": [{"straight_m": 2.0}]}]},
        "robot": {"initial": {"mode": mode, **robot}}})


def true_ranges(sim, k: int) -> np.ndarray:
    """The noiseless distance along each beam of rangefinder `k` now [m] (inf: none)."""
    origin, dirs = sim.rays.world_rays(k, sim.data)
    n = len(dirs)
    geom, dist = np.zeros(n, dtype=np.int32), np.zeros(n)
    body = sim.rays._body[k]
    mujoco.mj_multiRay(sim.model, sim.data, origin, dirs.ravel(), None, 1, body, geom, dist,
                       None, n, 100.0)
    return np.where(geom >= 0, dist, np.inf)


def test_scans_come_at_10_hz_with_the_datasheet_noise_range_and_delivery_time():
    truth: dict[float, np.ndarray] = {}
    pairs, ages = [], []

    def record(loop: RunLoop) -> None:
        t = round(loop.robot.time_s, 6)
        if abs(t * 10.0 - round(t * 10.0)) < 1e-6:  # a scan's instant: the state it saw
            truth[t] = true_ranges(loop.robot, 0)
        scan = loop.observation.range_scans[0]
        if scan.time_s > (pairs[-1][2] if pairs else -np.inf):  # a new one has come
            ages.append(loop.observation.time_s - scan.time_s)
            pairs.append((scan.ranges_m.copy(), truth[round(scan.time_s, 6)], scan.time_s))

    closed_loop(tunnel_scenario("balance", 0.5, 2.0), 2.0, after_command=(record,))
    # 10 Hz from the start; each scan arrives the part's delivery time after its instant.
    assert len(pairs) == 20
    np.testing.assert_allclose(ages, URG_04LX.delivery_s, atol=1e-9)
    seen = np.array([p[0] for p in pairs])
    true = np.array([p[1] for p in pairs])
    readable = (true >= URG_04LX.min_range_m + 0.05) & (true <= URG_04LX.max_range_m - 0.2)
    out = true > URG_04LX.max_range_m + 0.2
    assert readable.sum() > 2000 and out.sum() > 1000
    assert np.isnan(seen[out]).all() and np.isfinite(seen[readable]).all()
    err = (seen - true)[readable]
    sigma = URG_04LX.sigma_m(true[readable])
    z = err / sigma
    assert abs(z.mean()) < 0.05
    assert 0.9 < z.std() < 1.1
    # Whole millimetres.
    np.testing.assert_allclose(seen[readable] * 1e3, np.round(seen[readable] * 1e3), atol=1e-6)


def axle_x_m(sim) -> float:
    """Where the drive wheels' axle is along the world's x now [m] (ground truth)."""
    ids = [mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_BODY, f"{side}_wheel")
           for side in ("left", "right")]
    return float(sim.data.xpos[ids, 0].mean())


def mapped(scenario: Scenario, seconds: float) -> tuple[CeilingMap, RunLoop]:
    """A ceiling map fed by the robot's own readings and estimate, the robot standing
    (balancing, or crawling) still at s = 0."""
    maps: list[CeilingMap] = []

    def feed(loop: RunLoop) -> None:
        supervisor = loop.controller
        if not maps:
            maps.append(CeilingMap(loop.robot.rangefinder_mounts, supervisor.dynamics))
        maps[0].update(loop.observation, supervisor.estimator.quat, 0.0, 0.0)

    loop, _ = closed_loop(scenario, seconds, after_command=(feed,))
    return maps[0], loop


@pytest.mark.parametrize("clearance_m", [0.45, 0.6])
def test_balancing_robot_sees_the_mouth_and_bounds_the_clearance_from_above(clearance_m):
    ceiling, loop = mapped(tunnel_scenario("balance", clearance_m, 3.0), 1.0)
    assert ceiling.scans == 10
    over = ceiling.overhang(0.0, 6.0, 1.2)
    assert over is not None
    assert abs(over.s_m - (3.0 - axle_x_m(loop.robot))) < 0.1
    # From above it sees the front face and the top: the lowest surface is the face's
    # bottom edge, within a row or two of the clearance, never under it by more.
    assert clearance_m - 0.02 <= over.upper_m <= clearance_m + 0.06
    assert over.underside_m == np.inf  # not seen from below
    # Nothing else hangs over the way: none before the mouth.
    assert ceiling.overhang(0.0, 2.9, 2.4) is None


@pytest.mark.parametrize("clearance_m", [0.43, 0.5])
def test_crawling_robot_measures_the_underside_ahead(clearance_m):
    ceiling, loop = mapped(tunnel_scenario("crawl", clearance_m, 1.2, torso_height_m=0.32), 1.0)
    over = ceiling.overhang(0.0, 4.0, 1.0)
    assert over is not None
    # The mouth where it is; the underside measured to about a centimetre.
    assert abs(over.s_m - (1.2 - axle_x_m(loop.robot))) < 0.1
    assert abs(over.underside_m - clearance_m) < 0.012
    assert abs(over.upper_m - clearance_m) < 0.012
    assert over.unseen_s_m > 2.0


def test_a_scan_that_arrives_late_is_placed_where_it_was_taken():
    # Hand-made readings: the standing robot driving at 1 m/s under a ceiling 1.0 m high
    # that starts 1.5 m ahead of where the axle was at the scan's instant; the scan
    # arrives 0.2 s later, 0.2 m further on.
    dyn = Dynamics()
    quat, q = pitch_quat(0.0), balanced_stance(DEFAULT_COM_HEIGHT_M["stand"], dyn)
    ceiling = CeilingMap((head_rangefinder(),), dyn)
    ceiling.dyn.update(quat, q)
    pin.updateFramePlacements(ceiling.dyn.model, ceiling.dyn.data)
    origin, dirs = ceiling.beams(0)
    height, mouth = 1.0, 1.5
    r = (height - origin[2]) / dirs[:, 2]
    under = (dirs[:, 2] > 0.05) & (origin[0] + r * dirs[:, 0] > mouth) & (r < 4.0)
    ranges = np.where(under, r, np.nan)
    assert under.sum() > 20
    zeros = np.zeros(len(q))
    none = RangeScan(-np.inf, np.full(len(ranges), np.nan))
    for k in range(201):
        t = k * 1e-3
        obs = Observation(t, np.zeros(3), np.zeros(3), q, zeros, np.zeros((2, 3)),
                          np.zeros((2, 3)), range_scans=(RangeScan(0.0, ranges) if k == 200
                                                         else none,))
        came = ceiling.update(obs, quat, 1.0 * t, 0.5 + 1.0 * t)
    assert came
    over = ceiling.overhang(0.0, 4.0, 1.2)
    assert over is not None
    assert abs(over.s_m - mouth) <= ceiling.config.column_m  # not 0.2 m further on
    assert height <= over.upper_m <= height + ceiling.config.row_m
