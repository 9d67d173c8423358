"""Fall and body-contact judgement on hand-made telemetry."""

from __future__ import annotations

import numpy as np

from wheelleg.eval.metrics import body_contact_mask, episodes, fall_time


def _tel(modes: list[str], knee: list[int]) -> dict[str, np.ndarray]:
    n = len(modes)
    return {"time_s": 0.001 * np.arange(n), "mode": np.array(modes),
            "contacts_knee": np.array(knee, dtype=float),
            "contacts_body": np.zeros(n), "contacts_floor_hit": np.zeros(n),
            "base_z_m": np.full(n, 0.4)}


def test_knees_down_while_holding_a_kneeling_placement_are_no_fall():
    tel = _tel(["hold"] * 4, [1, 1, 1, 1])
    assert fall_time(tel, placed_kneeling=True) is None
    assert episodes(body_contact_mask(tel, placed_kneeling=True)) == 0
    # The same contacts from a robot not placed kneeling: it fell onto its knees.
    assert fall_time(tel) == 0.0
    assert episodes(body_contact_mask(tel)) == 1


def test_a_knee_touching_after_the_placement_is_handed_on_is_a_fall():
    tel = _tel(["hold", "hold", "crawl", "crawl", "crawl"], [1, 1, 0, 0, 1])
    assert np.isclose(fall_time(tel, placed_kneeling=True), 0.004)
    assert episodes(body_contact_mask(tel, placed_kneeling=True)) == 1
