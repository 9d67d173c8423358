"""The figures show each quantity only where it means something, at a readable scale."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

from wheelleg.scenarios.schema import Scenario
from wheelleg.viz.plots import kneeling_interval
from wheelleg.viz.style import least_span, title
from wheelleg.viz.tunnel_plots import centreline_distance


def test_the_kneeling_stable_region_spans_the_kneeling_only():
    t = 0.001 * np.arange(5000)
    mode = np.array(["balance"] * 1000 + ["kneel"] * 3000 + ["kneel_to_crawl"] * 1000)
    knee = ((t >= 2.5) & (t < 4.2)).astype(float)
    tel = {"time_s": t, "mode": mode, "contacts_knee": knee}
    assert kneeling_interval(tel) == pytest.approx((2.5, 3.999))
    tel["contacts_knee"][:] = 0.0
    assert kneeling_interval(tel) is None


def test_the_distance_from_the_centreline_is_drawn_inside_the_tunnel_only():
    sc = Scenario.model_validate({"description": "t", "duration_s": 1.0, "world": {"tunnels": [
        {"start": {"x_m": 2.0}, "clearance_m": 0.5, "width_m": 0.8,
         "segments": [{"straight_m": 3.0}]}]}})
    x = np.linspace(0.0, 7.0, 71)
    d = centreline_distance(sc.world.tunnels[0], np.column_stack((x, np.full_like(x, 0.05))))
    inside = (x > 2.0 + 1e-6) & (x < 5.0 - 1e-6)
    assert np.all(np.isnan(d[~inside]))
    np.testing.assert_allclose(d[inside], 0.05)


def test_a_quantity_that_stays_put_is_drawn_flat_not_blown_up_into_its_noise():
    fig, ax = plt.subplots()
    ax.plot(np.arange(100), 1e-11 * np.sin(np.arange(100)))
    least_span(ax, 0.1)
    lo, hi = ax.get_ylim()
    assert hi - lo == pytest.approx(0.1) and lo < 0.0 < hi
    ax.plot(np.arange(100), np.arange(100.0))  # a real motion keeps its own scale
    ax.relim()
    ax.autoscale()
    least_span(ax, 0.1)
    assert ax.get_ylim()[1] - ax.get_ylim()[0] > 99.0
    # A long title is wrapped rather than cut off at the figure's edge.
    title(ax, "mission: " + "a description far too long to fit on one line " * 3)
    assert ax.get_title().count("\n") >= 1
    plt.close(fig)
