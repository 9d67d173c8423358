"""How low and how tight a passage the crawl mode passes without touching it.

Two descending scans, each stopping at the first failure (passing is monotonic in both):

- clearance: a 1.5 m straight tunnel, 0.80 m wide, the torso at the bottom of its
  reach;
- curve radius: 1 m straight, a 90 deg left curve of that centreline radius, 1 m
  straight, 0.80 m wide (the paper's channel) and 0.60 m high, the torso near the top
  of its reach (0.47 m), where hip roll turns tightest.

The robot follows the tunnel's centreline on its own odometry at `--speed` (>= 0.3 m/s).
A trial passes when the whole robot leaves the tunnel with no tunnel contact, no body
contact and no fall. Every trial goes through the real run pipeline (`run_scenario`).

    .venv/bin/python benchmarks/sweep_crawl.py [--speed 0.35] [--width 0.8]
        [--out runs/sweep_crawl.csv]

Writes the table as CSV and prints it. Each trial simulates some 10-30 s (about a
third of that in wall time on this machine).
"""

from __future__ import annotations

import argparse
import csv
import os
import tempfile
from math import pi
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from wheelleg.control.path_follower import RUN_OUT_M
from wheelleg.eval.runner import run_scenario
from wheelleg.models.crawl_kinematics import reach
from wheelleg.scenarios.schema import Scenario

CLEARANCES_M = (0.42, 0.41, 0.40, 0.395, 0.39, 0.385, 0.38)
"""Ceiling heights tried, highest first [m]."""
RADII_M = (3.0, 2.75, 2.5, 2.25, 2.0, 1.75, 1.5)
"""Curve centreline radii tried, widest first [m]."""
TURN_TORSO_HEIGHT_M = 0.47
"""Torso height of the curve trials [m] (hip roll turns tightest near the top)."""
START_TO_ENTRANCE_M = 1.2
"""The robot's torso origin starts this far before the entrance [m] (its head 0.34 m)."""
FIELDS = ("test", "clearance_m", "radius_m", "width_m", "speed_mps", "ok", "passed",
          "tunnel_contacts", "body_contacts", "fell", "min_clearance_m",
          "lateral_error_max_m", "time_s")


def trial(segments: list[dict], clearance: float, width: float, speed: float,
          torso_height: float, out: Path) -> dict:
    """Run one tunnel: the metrics, and `ok` when it was passed cleanly."""
    length = sum(s.get("straight_m", 0.0) + s.get("arc_radius_m", 0.0) * pi / 2
                 for s in segments)
    # The wrist wheels' travel is a little less than this: start to exit, and the run-out.
    travel = START_TO_ENTRANCE_M + length + RUN_OUT_M
    scenario = Scenario.model_validate({
        "description": "crawl sweep trial",
        "duration_s": round(travel / speed + 5.0, 1),
        "world": {"tunnels": [{"start": {"x_m": START_TO_ENTRANCE_M}, "clearance_m": clearance,
                               "width_m": width, "segments": segments}]},
        "robot": {"initial": {"mode": "crawl", "torso_height_m": torso_height}},
        "operator": {"path": {"follow_tunnel": 0, "speed_mps": speed}},
    })
    m = run_scenario(scenario, out, plots=False).metrics
    ok = (m.get("passed") is True and m.get("tunnel_contacts") == 0
          and m.get("body_contacts") == 0 and m.get("fell") is False)
    return {**{k: m.get(k) for k in FIELDS}, "ok": ok}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=0.35, help="path speed [m/s]")
    ap.add_argument("--width", type=float, default=0.80, help="tunnel width [m]")
    ap.add_argument("--out", type=Path, default=Path("runs/sweep_crawl.csv"))
    args = ap.parse_args()
    h_min = reach()[0]
    rows: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        scans = (
            ("clearance", [(c, None) for c in CLEARANCES_M]),
            ("curve", [(0.60, r) for r in RADII_M]),
        )
        for test, cases in scans:
            for k, (clearance, radius) in enumerate(cases):
                if radius is None:
                    segments = [{"straight_m": 1.5}]
                    height = h_min
                else:
                    segments = [{"straight_m": 1.0}, {"arc_radius_m": radius, "angle_deg": 90.0},
                                {"straight_m": 1.0}]
                    height = TURN_TORSO_HEIGHT_M
                row = trial(segments, clearance, args.width, args.speed, height,
                            Path(tmp) / f"{test}{k}")
                row.update(test=test, clearance_m=clearance, radius_m=radius,
                           width_m=args.width, speed_mps=args.speed)
                rows.append(row)
                print(" ".join(f"{f}={row[f]}" for f in FIELDS), flush=True)
                if not row["ok"]:
                    break
    args.out.parent.mkdir(parents=True, exist_ok=True)
    with args.out.open("w", newline="") as f:
        w = csv.DictWriter(f, FIELDS)
        w.writeheader()
        w.writerows(rows)
    print(f"\n{'test':10s} {'clearance m':>11s} {'radius m':>9s} {'ok':>5s} {'contacts':>8s} "
          f"{'gap m':>7s} {'lat m':>6s} {'time s':>7s}")
    for r in rows:
        gap = r["min_clearance_m"]
        print(f"{r['test']:10s} {r['clearance_m']:11.3f} {r['radius_m'] or '-':>9} "
              f"{'yes' if r['ok'] else 'no':>5s} {r['tunnel_contacts']!s:>8s} "
              f"{gap if gap is None else f'{gap:.3f}':>7} "
              f"{r['lateral_error_max_m'] or float('nan'):6.3f} {r['time_s'] or float('nan'):7.1f}")
    for test, key in (("clearance", "clearance_m"), ("curve", "radius_m")):
        passed = [r[key] for r in rows if r["test"] == test and r["ok"]]
        print(f"{test}: {'lowest' if test == 'clearance' else 'tightest'} passed "
              f"{min(passed) if passed else 'none'} m")
    print(f"table: {args.out}")


if __name__ == "__main__":
    main()
