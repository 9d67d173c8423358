"""Running a campaign's trials: on a local process pool or as Ray tasks.

Each trial is a run of its resolved scenario (`run_scenario`, plots off); a worker
that fails outside the runner (which catches everything inside a run) gives the trial
an error instead of stopping the campaign. BLAS is pinned to one thread in every
worker: the workers already fill the cores.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import tempfile
from collections.abc import Iterator
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from tqdm import tqdm

from wheelleg.eval.campaign.draw import Trial
from wheelleg.eval.runner import run_scenario
from wheelleg.scenarios.schema import Scenario

BLAS_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
"""Environment variables that size the BLAS/OpenMP thread pools."""

Results = tuple[dict[int, dict[str, Any]], bool]
"""{trial index: metrics} and whether Ctrl-C stopped the campaign."""


def pin_blas() -> None:
    """One BLAS/OpenMP thread in this process: campaign workers already fill the cores,
    and the controllers' small matrices only lose to threading."""
    for var in BLAS_VARS:
        os.environ[var] = "1"
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(limits=1)


def _init_local_worker() -> None:
    pin_blas()
    # Ctrl-C reaches every process of the group: the driver stops the campaign, and a
    # running trial ends cleanly by the runner's own handler; an idle worker ignores it.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@contextmanager
def _blas_env() -> Iterator[None]:
    """BLAS_VARS set to 1 while worker processes are spawned, so that they inherit it
    before numpy loads its BLAS (the initializer's setting comes after the imports)."""
    old = {v: os.environ.get(v) for v in BLAS_VARS}
    os.environ.update(dict.fromkeys(BLAS_VARS, "1"))
    try:
        yield
    finally:
        for var, value in old.items():
            if value is None:
                os.environ.pop(var, None)
            else:
                os.environ[var] = value


def run_trial(scenario: Scenario, out_dir: Path, keep_telemetry: bool,
              engine: str = "mujoco") -> dict[str, Any]:
    """Runs one trial into `out_dir` (plots off) on the physics `engine` and returns its
    metrics. The telemetry of a successful trial is not written unless `keep_telemetry`
    (its metrics come from the telemetry in memory): the trial's scenario file
    reproduces it."""
    # No progress line: the campaign's own bar is the terminal's.
    return run_scenario(scenario, out_dir, plots=False, progress=False, engine=engine,
                        telemetry=keep_telemetry).metrics


def run_trial_shipped(scenario: Scenario, keep_telemetry: bool,
                      engine: str = "mujoco") -> tuple[dict[str, Any], dict[str, bytes]]:
    """`run_trial` in a temporary folder, returning its metrics and the files of its
    run folder ({relative path: content}): a Ray worker on another machine does not
    share the driver's disk."""
    pin_blas()
    with tempfile.TemporaryDirectory(prefix="wheelleg-trial-") as tmp:
        root = Path(tmp)
        metrics = run_trial(scenario, root, keep_telemetry, engine)
        files = {p.relative_to(root).as_posix(): p.read_bytes()
                 for p in sorted(root.rglob("*")) if p.is_file()}
    return metrics, files


def _crashed(exc: BaseException) -> dict[str, Any]:
    """The metrics of a trial whose worker failed outside the runner: a worker killed,
    a broken pool."""
    return {"completed": False, "success": False, "fell": None,
            "error": f"worker failed: {type(exc).__name__}: {exc}"}


def run_local(trials: list[Trial], dirs: list[Path], workers: int, keep_telemetry: bool,
              engine: str, bar: tqdm) -> Results:
    """The trials on a pool of `workers` local processes, each into its folder."""
    results: dict[int, dict[str, Any]] = {}
    context = multiprocessing.get_context("spawn")  # fork would copy the driver's threads
    with _blas_env(), ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                          initializer=_init_local_worker) as pool:
        futures: dict[Future, Trial] = {
            pool.submit(run_trial, t.scenario, d, keep_telemetry, engine): t
            for t, d in zip(trials, dirs, strict=True)}
        try:
            for future in as_completed(futures):
                trial = futures[future]
                try:
                    results[trial.index] = future.result()
                except Exception as exc:
                    results[trial.index] = _crashed(exc)
                bar.update()
        except KeyboardInterrupt:
            for future in futures:
                future.cancel()
            return results, True
    return results, False


def run_ray(trials: list[Trial], dirs: list[Path], workers: int | None, address: str | None,
            keep_telemetry: bool, engine: str, bar: tqdm) -> Results:
    """The trials as Ray tasks, at most `workers` at once (default: the cluster's
    CPUs), each run folder shipped back into its folder."""
    import ray

    started = not ray.is_initialized()
    if started:
        # "local" forces a new instance instead of joining one found on this machine.
        ray.init(address=address or "local", num_cpus=None if address else workers,
                 include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": dict.fromkeys(BLAS_VARS, "1")})
    results: dict[int, dict[str, Any]] = {}
    pending: dict[Any, int] = {}
    try:
        task = ray.remote(num_cpus=1)(run_trial_shipped)
        limit = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        queue = list(range(len(trials)))
        while queue or pending:
            while queue and len(pending) < limit:
                k = queue.pop(0)
                pending[task.remote(trials[k].scenario, keep_telemetry, engine)] = k
            done, _ = ray.wait(list(pending), num_returns=1)
            k = pending.pop(done[0])
            try:
                metrics, files = ray.get(done[0])
            except Exception as exc:
                results[trials[k].index] = _crashed(exc)
            else:
                for rel, content in files.items():
                    target = dirs[k] / rel
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.write_bytes(content)
                results[trials[k].index] = metrics
            bar.update()
    except KeyboardInterrupt:
        for ref in pending:
            ray.cancel(ref)
        return results, True
    finally:
        if started:
            ray.shutdown()
    return results, False
