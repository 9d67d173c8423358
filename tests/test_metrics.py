"""What the generic and the balance metrics mean, on hand-made telemetry."""

from __future__ import annotations

import numpy as np
import pytest

from wheelleg.eval.balance_metrics import push_metrics, tracking_metrics
from wheelleg.eval.metrics import (
    LANDING_S,
    body_contact_mask,
    episodes,
    fall_time,
    generic_metrics,
)
from wheelleg.scenarios.schema import Scenario


def _tel(modes: list[str], knee: list[int], knee_force: list[float] | None = None
         ) -> dict[str, np.ndarray]:
    n = len(modes)
    return {"time_s": 0.001 * np.arange(n), "mode": np.array(modes),
            "contacts_knee": np.array(knee, dtype=float),
            "knee_force_n": np.array(knee_force if knee_force is not None else
                                     [100.0 * k for k in knee], dtype=float),
            "contacts_body": np.zeros(n), "contacts_floor_hit": np.zeros(n),
            "base_z_m": np.full(n, 0.4)}


def test_knees_down_while_holding_a_kneeling_placement_are_no_fall():
    tel = _tel(["hold"] * 4, [1, 1, 1, 1])
    t = tel["time_s"]
    assert fall_time(tel, placed_kneeling=True) is None
    assert episodes(body_contact_mask(tel, placed_kneeling=True), t) == 0
    # The same contacts from a robot not placed kneeling: it fell onto its knees.
    assert fall_time(tel) == 0.0
    assert episodes(body_contact_mask(tel), t) == 1


def test_a_knee_touching_after_the_placement_is_handed_on_is_a_fall():
    tel = _tel(["hold", "hold", "crawl", "crawl", "crawl"], [1, 1, 0, 0, 1])
    assert np.isclose(fall_time(tel, placed_kneeling=True), 0.004)
    assert episodes(body_contact_mask(tel, placed_kneeling=True), tel["time_s"]) == 1


def test_a_knee_brushing_a_tunnel_wall_while_crawling_is_a_contact_not_a_fall():
    # The pad touches a wall (a contact, no force on the floor), then the floor.
    tel = _tel(["crawl"] * 6, [0, 1, 1, 0, 0, 0], [0.0] * 6)
    assert fall_time(tel) is None
    assert episodes(body_contact_mask(tel), tel["time_s"]) == 1
    tel["contacts_knee"][5], tel["knee_force_n"][5] = 1.0, 80.0
    assert fall_time(tel) == pytest.approx(0.005)


def test_contacts_that_let_go_for_less_than_the_gap_are_one_episode():
    t = 0.001 * np.arange(3000)
    rubbing = (t > 0.5) & (t < 1.5) & (np.arange(t.size) % 7 == 0)  # on, off every 7 ms
    assert episodes(rubbing, t) == 1
    apart = ((t > 0.5) & (t < 0.6)) | ((t > 1.5) & (t < 1.6))  # 0.9 s apart: two
    assert episodes(apart, t) == 2
    assert episodes(np.zeros_like(t, dtype=bool), t) == 0


def _feet(tel: dict[str, np.ndarray], n: int, xs: dict[str, float], z: float = 0.0) -> None:
    for name, x in xs.items():
        for side, y in (("left", 0.16), ("right", -0.16)):
            tel[f"foot_{side}_{name}_x_m"] = np.full(n, x)
            tel[f"foot_{side}_{name}_y_m"] = np.full(n, y)
            tel[f"foot_{side}_{name}_z_m"] = np.full(n, z)


def test_the_support_margin_is_over_the_statically_stable_phases_only():
    """Balancing on two wheels (no support area: a negative margin that means nothing),
    then kneeling down: the margin counts once the landing is over, `LANDING_S` after
    the knees' touch of the floor (the impact rocks the wheels off the floor for a
    moment); a wheel lifted later counts."""
    n = 3000
    modes = ["balance"] * 500 + ["kneel"] * 2500
    knee = [0] * 1000 + [1] * 2000
    tel = _tel(modes, knee)
    _feet(tel, n, {"wheel": 0.0, "knee": 0.3})
    _feet(tel, n, {"wrist_wheel": 0.5}, z=0.2)  # wrist wheels in the air
    for side in ("left", "right"):  # knee pads down from row 1000
        tel[f"foot_{side}_knee_z_m"][:1000] = 0.1
    tel["com_world_x_m"] = np.full(n, 0.1)
    tel["com_world_y_m"] = np.zeros(n)
    tel["theta_rad"] = tel["torso_pitch_rad"] = np.zeros(n)
    landing = slice(1000, 1000 + round(0.8 * LANDING_S / 0.001))
    for side in ("left", "right"):  # the touch-down rocks the wheels 8 mm up
        tel[f"foot_{side}_wheel_z_m"][landing] = 0.008
    m = generic_metrics(tel)
    # Kneeling on wheels (x = 0) and pads (x = 0.3): the CoM at x = 0.1 is 0.1 m inside.
    assert m["static_support_margin_min_m"] == pytest.approx(0.1)
    # Rocked onto its pads after the landing: the CoM is 0.2 m behind their line.
    for side in ("left", "right"):
        tel[f"foot_{side}_wheel_z_m"][2500:2600] = 0.008
    assert generic_metrics(tel)["static_support_margin_min_m"] == pytest.approx(-0.2)
    tel["mode"][:] = "balance"
    assert generic_metrics(tel)["static_support_margin_min_m"] is None


def _scenario(**keys) -> Scenario:
    return Scenario.model_validate({"description": "t", "duration_s": 10.0, **keys})


def test_a_tracking_error_nobody_asked_for_is_null():
    t = 0.001 * np.arange(5000)
    tel = {"time_s": t, "v_mps": np.full(t.size, 0.5), "v_cmd_mps": np.full(t.size, 0.5),
           "yaw_rate_radps": np.full(t.size, 1e-12), "yaw_rate_cmd_radps": np.zeros(t.size)}
    m = tracking_metrics(tel, _scenario(operator={"timeline": [{"t_s": 0.0, "v_mps": 0.5}]}))
    assert m["v_rmse_mps"] == pytest.approx(0.0) and m["yaw_rate_rmse_radps"] is None
    # Asked to turn at 0.5 rad/s, it did not: the error is measured.
    turning = _scenario(operator={"timeline": [{"t_s": 0.0, "yaw_rate_radps": 0.5}]})
    tel["yaw_rate_cmd_radps"] = np.full(t.size, 0.5)
    assert tracking_metrics(tel, turning)["yaw_rate_rmse_radps"] == pytest.approx(0.5)
    assert tracking_metrics(tel, turning)["v_rmse_mps"] is None


def test_push_metrics_read_the_push_in_its_own_direction():
    """A 50 N s push towards the robot's left is recovered: it reads 50 N s to the left,
    nothing forward or backward (a sideways push read 0 N s along the heading)."""
    t = 0.001 * np.arange(4000)
    tel = {"time_s": t, "v_mps": np.zeros(t.size), "theta_rad": np.zeros(t.size),
           "yaw_w_rad": np.full(t.size, np.pi / 2),  # heading +y: world -x is its left
           "contacts_floor_hit": np.zeros(t.size), "contacts_knee": np.zeros(t.size),
           "knee_force_n": np.zeros(t.size), "base_z_m": np.full(t.size, 0.8),
           "mode": np.array(["balance"] * t.size)}
    push = {"t_s": 1.0, "force_n": [-500.0, 0.0, 0.0], "duration_s": 0.1}
    m = push_metrics(tel, _scenario(disturbances={"pushes": [push]}))
    assert m["max_push_recovered_left_Ns"] == pytest.approx(50.0)
    assert m["max_push_recovered_fwd_Ns"] is None and m["max_push_recovered_right_Ns"] is None
    assert m["max_push_recovered_Ns"] == pytest.approx(50.0)
    # Falling after it: pushed that way, recovered nothing.
    tel["base_z_m"][2000:] = 0.05
    assert push_metrics(tel, _scenario(disturbances={"pushes": [push]}))[
        "max_push_recovered_left_Ns"] == 0.0


def test_the_metrics_document_names_every_metric_the_catalogue_declares():
    from pathlib import Path

    from wheelleg.eval.catalogue import GROUPS, RUN_METRICS
    from wheelleg.eval.drive_metrics import drive_metrics

    text = (Path(__file__).resolve().parents[1] / "docs" / "metrics.md").read_text()
    names = {*RUN_METRICS, *generic_metrics.names, *drive_metrics.names,
             *(n for g in GROUPS for n in g.names)}
    for name in names:
        # `max_push_recovered_*_Ns` is written once with its direction suffixes.
        shown = f"`{name}`" in text or (name.startswith("max_push_recovered_")
                                        and f"`_{name.split('_')[-2]}_Ns`" in text)
        assert shown, name
