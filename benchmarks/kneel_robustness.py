"""Robustness of kneeling down (Experiment 5.3) to model errors: the built-in `kneel`
scenario, 20 times, with the simulated robot's link masses scaled by up to +-10 % and its
torso CoM offset by up to +-2 cm along each axis (`robot.perturbation.mass_scale`,
`com_offset_m`), drawn uniformly with `--seed`. The controllers keep the nominal model.

A run passes when the robot ends kneeling with its CoM inside the stable region (24) of
the simulated robot, nothing but the wheels and knee pads touching, and no fall.

Each run is the scenario's run (`eval.runner.run_scenario`, no plots), scored by its own
metrics (`eval.kneel_metrics`, `eval.metrics`). Each run simulates 10 s (about 3 s of
wall time on this machine).

    .venv/bin/python benchmarks/kneel_robustness.py [--runs 20] [--seed 5]
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np

from wheelleg.eval.runner import run_scenario
from wheelleg.scenarios import load_scenario
from wheelleg.scenarios.schema import Scenario

MASS_SCALE = (0.9, 1.1)
"""Range of the factor on every link mass [-]."""
COM_OFFSET_M = 0.02
"""Largest torso CoM offset along each axis [m]."""


def simulate(scenario: Scenario, out: Path) -> dict:
    """One run of the kneel scenario; its metrics."""
    return run_scenario(scenario, out, plots=False).metrics


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=5)
    args = ap.parse_args()
    rng = np.random.default_rng(args.seed)
    base = load_scenario("kneel").model_dump()
    header = (f"{'run':>3} {'mass':>5} {'dx mm':>6} {'dy mm':>6} {'dz mm':>6} "
              f"{'P_x mm':>7} {'region mm':>11} {'margin mm':>9} {'v_z mps':>8} "
              f"{'settle s':>8} {'contacts':>8}  ok")
    print(header)
    failures = 0
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.runs):
            mass = float(rng.uniform(*MASS_SCALE))
            offset = [float(v) for v in rng.uniform(-COM_OFFSET_M, COM_OFFSET_M, 3)]
            body = {**base, "robot": {**base["robot"], "perturbation": {
                **base["robot"]["perturbation"], "mass_scale": mass, "com_offset_m": offset}}}
            scenario = Scenario.model_validate(body)
            m = simulate(scenario, Path(tmp) / f"run{k}")
            p_min, p_max = m["stable_region_m"]
            contacts = m["body_contacts"] + m["wrist_wheel_contacts"]
            ok = (not m["fell"] and contacts == 0 and m["impact_vz_mps"] is not None
                  and p_min < m["kneel_com_x_m"] < p_max)
            failures += not ok
            settle, vz = m["settle_time_s"], m["impact_vz_mps"]
            print(f"{k:3d} {mass:5.3f} {1e3 * offset[0]:+6.1f} {1e3 * offset[1]:+6.1f} "
                  f"{1e3 * offset[2]:+6.1f} {1e3 * m['kneel_com_x_m']:7.1f} "
                  f"{1e3 * p_min:5.0f}-{1e3 * p_max:<5.0f} "
                  f"{1e3 * min(m['kneel_margin_rear_m'], m['kneel_margin_front_m']):9.1f} "
                  f"{'-' if vz is None else f'{vz:+.3f}':>8} "
                  f"{'-' if settle is None else f'{settle:.2f}':>8} {contacts:8d}  "
                  f"{'yes' if ok else 'NO'}")
    print(f"{args.runs - failures}/{args.runs} runs end kneeling inside the stable region")
    raise SystemExit(1 if failures else 0)


if __name__ == "__main__":
    main()
