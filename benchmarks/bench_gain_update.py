"""Cost of the balance controller's gain update (12)-(15) against SciPy's exact solve.

The sequence is a squat-to-stand: h ramps from 0.48 to 0.72 m over 5 s of 1 ms control
cycles, the gain updated every 5 cycles (1000 updates). The inertias that go with h are
those of the dynamics library at the balanced stances of the nominal robot, arms down:
I_CoMy 2.50 -> 3.15 kg m^2, I_gamma 1.47 -> 1.22 kg m^2, taken linear in h.

Run: .venv/bin/python benchmarks/bench_gain_update.py
"""

import os

# One BLAS thread, as in the control process; set before numpy is imported.
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import time  # noqa: E402
from collections import Counter  # noqa: E402

import numpy as np  # noqa: E402

try:
    from threadpoolctl import threadpool_limits
except ImportError:
    threadpool_limits = None

from wheelleg.control.lqr import GainSchedule, exact_gain  # noqa: E402
from wheelleg.models.wheeled_inverted_pendulum import WipParams  # noqa: E402
from wheelleg.robot.params import DEFAULT  # noqa: E402

CYCLE_S = 0.001
"""Control period [s]."""
UPDATE_EVERY = 5
"""Control cycles between gain updates."""
DURATION_S = 5.0
"""Length of the squat-to-stand [s]."""
REPEATS = 5
"""Times the sequence is run for the schedule's statistics (SciPy: once)."""


def sequence() -> list[tuple[float, float, float]]:
    """(h [m], I_theta [kg m^2], I_gamma [kg m^2]) at each gain update."""
    n = round(DURATION_S / CYCLE_S) // UPDATE_EVERY
    s = np.linspace(0.0, 1.0, n)
    h = 0.48 + 0.24 * s
    I_comy = 2.50 + 0.65 * s
    I_gamma = 1.47 - 0.25 * s
    M_b = DEFAULT.masses.body_kg
    return [(float(a), float(c + M_b * a * a), float(g))
            for a, c, g in zip(h, I_comy, I_gamma, strict=True)]


def stats(t_us: np.ndarray) -> str:
    p50, p99 = np.percentile(t_us, [50, 99])
    return f"p50 {p50:8.1f} us   p99 {p99:8.1f} us   max {t_us.max():8.1f} us"


_VEC = np.ones(4)


def dummy(n: int) -> None:
    """n tiny numpy operations: a job of fixed work, to show the machine's own jitter."""
    for _ in range(n):
        _VEC @ _VEC


def main() -> None:
    seq = sequence()
    schedule = GainSchedule()
    methods: Counter[str] = Counter()
    clock = time.perf_counter_ns

    def run(n_dummy: int) -> tuple[np.ndarray, np.ndarray]:
        """Times [us] of each update of the sequence, and of a dummy job of `n_dummy`
        operations run right after each (same conditions)."""
        # The controller's first update (exact solve) happens at start-up, outside the loop.
        schedule.reset()
        schedule.update(*seq[0])
        ours, other = np.empty(len(seq) - 1), np.empty(len(seq) - 1)
        for i, a in enumerate(seq[1:]):
            t0 = clock()
            schedule.update(*a)
            t1 = clock()
            dummy(n_dummy)
            t2 = clock()
            ours[i], other[i] = (t1 - t0) * 1e-3, (t2 - t1) * 1e-3
            methods[schedule.last_method] += 1
        return ours, other

    # Size the dummy job to the schedule's median.
    median = np.median(run(0)[0])
    n = 1
    while np.median(run(n)[1]) < median:
        n += 1
    methods.clear()
    ours, floor = (np.concatenate(t) for t in zip(*(run(n) for _ in range(REPEATS)), strict=True))

    ref = np.empty(len(seq))
    for i, a in enumerate(seq):
        t0 = clock()
        exact_gain(WipParams.from_robot(*a))
        ref[i] = (clock() - t0) * 1e-3

    # Accuracy along the same sequence (outside the timing).
    schedule.reset()
    err = [np.linalg.norm(schedule.update(*a) - (K := exact_gain(WipParams.from_robot(*a))))
           / np.linalg.norm(K) for a in seq]

    print(f"{len(seq)} updates (h 0.48 -> 0.72 m over {DURATION_S:g} s, every {UPDATE_EVERY} "
          f"cycles of {CYCLE_S * 1e3:g} ms), schedule run {REPEATS} times")
    print(f"GainSchedule.update : {stats(ours)}   {dict(methods)}")
    print(f"SciPy exact (6x6)   : {stats(ref)}")
    r50 = np.percentile(ref, 50) / np.percentile(ours, 50)
    r99 = np.percentile(ref, 99) / np.percentile(ours, 99)
    print(f"SciPy / schedule    : {r50:.1f}x at p50, {r99:.1f}x at p99")
    print(f"machine jitter      : {stats(floor)}   (fixed dummy job of the same median, "
          "run after each update)")
    print(f"accuracy            : max relative Frobenius error {max(err):.2e}")


if __name__ == "__main__":
    if threadpool_limits is not None:
        with threadpool_limits(limits=1):
            main()
    else:
        main()
