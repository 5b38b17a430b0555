"""Sweeps on Dask (or in this process), with ``ppc sweep``'s ``results.csv`` byte for byte.

The driver loads and validates the sweep in Rust (``ppc_sweep::Sweep``), submits one task
per range of run indices, gathers the ranges' ``results.csv`` rows, and publishes header +
rows in run order with ``sweep.toml`` through the output-directory policy of every ppc
command. A task validates the same sweep text on its worker (once per worker process: the
plan is cached) and runs its range with the same executor as ``ppc sweep`` (metrics only,
a panic caught as an ``error`` row). Workers must see the sweep's base scenario at the same
absolute path (a shared file system, as with a ``LocalCluster``).
"""

from __future__ import annotations

import math
import os
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple, Union

from . import _ppc
from ._errors import SweepError

__all__ = ["sweep", "SweepResult", "run_range"]

#: What a task receives: (absolute sweep path, sweep text, force, fingerprint).
Spec = Tuple[str, str, bool, int]

_COUNT_KEYS = ("finished", "completed", "funnel_violated", "diverged", "error")


@dataclass
class SweepResult:
    """The result of :func:`sweep`.

    Attributes:
        out: the published output directory (``results.csv``, ``sweep.toml``).
        counts: ``total``, ``finished``, ``completed``, ``funnel_violated``, ``diverged``,
            ``error`` (runs that could not be built or panicked).
        notes: what publishing repaired or moved aside.
        warnings: the sweep's validation warnings (valid, but probably not meant).
        tasks: the number of Dask tasks (0 in this process).
    """

    out: Path
    counts: Dict[str, int]
    notes: List[str] = field(default_factory=list)
    warnings: List[str] = field(default_factory=list)
    tasks: int = 0

    @property
    def results_csv(self) -> Path:
        """The path of ``results.csv``."""
        return self.out / "results.csv"

    def to_pandas(self) -> Any:
        """``results.csv`` as a ``pandas.DataFrame`` (``ImportError`` without pandas)."""
        try:
            import pandas as pd  # type: ignore[import-untyped,unused-ignore]
        except ImportError as e:  # pragma: no cover - exercised with pandas hidden
            raise ImportError(
                "SweepResult.to_pandas() needs pandas, which is not installed: pip install "
                "pandas (results.csv is at SweepResult.results_csv)"
            ) from e
        return pd.read_csv(self.results_csv)


_PLANS: Dict[Tuple[str, int, bool], Any] = {}
_PLANS_LOCK = threading.Lock()
_PLANS_KEPT = 4


def _plan(spec: Spec) -> Any:
    """The validated plan of ``spec`` in this process (built once, then cached)."""
    path, text, force, fingerprint = spec
    key = (path, fingerprint, force)
    with _PLANS_LOCK:
        plan = _PLANS.get(key)
        if plan is None:
            plan = _ppc.SweepPlan.from_text(text, path, force)
            if plan.fingerprint != fingerprint:
                raise SweepError(
                    f"sweep `{path}`: the base scenario read on this worker differs from the "
                    "one the driver validated (changed meanwhile, or another file at that "
                    "path); workers need the same files at the same absolute paths",
                    kind="base",
                    file=path,
                )
            if len(_PLANS) >= _PLANS_KEPT:
                _PLANS.clear()
            _PLANS[key] = plan
    return plan


def run_range(
    spec: Spec, start: int, stop: int, controller: Any = None
) -> Tuple[str, Dict[str, int]]:
    """The Dask task: runs ``start <= i < stop`` of the sweep ``spec`` in this process (with
    the controller factory ``controller``, if given) and returns their ``results.csv`` rows
    (text) and counts."""
    rows, counts = _plan(spec).rows(start, stop, controller)
    return rows, counts


def _ranges(n: int, batch_size: Optional[int], client: Any) -> List[Tuple[int, int]]:
    if batch_size is None:
        try:
            threads = max(1, sum(client.nthreads().values()))
        except Exception:  # a client without nthreads(): assume one
            threads = 1
        batch_size = max(1, math.ceil(n / (4 * threads)))
    if batch_size < 1:
        raise ValueError(f"batch_size = {batch_size}: must be >= 1 (runs per Dask task)")
    return [(a, min(a + batch_size, n)) for a in range(0, n, batch_size)]


def _total(parts: List[Dict[str, int]], total: int) -> Dict[str, int]:
    counts = {k: 0 for k in _COUNT_KEYS}
    for c in parts:
        for k in _COUNT_KEYS:
            counts[k] += int(c[k])
    counts["total"] = total
    return counts


def sweep(
    sweep_file: Union[str, "os.PathLike[str]"],
    client: Any = None,
    out: Union[None, str, "os.PathLike[str]"] = None,
    *,
    force: bool = False,
    jobs: int = 0,
    batch_size: Optional[int] = None,
    controller: Any = None,
) -> SweepResult:
    """Runs a sweep file and publishes ``results.csv`` (byte for byte ``ppc sweep``'s) and
    ``sweep.toml`` into ``out`` (default ``runs/sweep-<name>``), under the output-directory
    policy of ``ppc sweep``.

    Args:
        sweep_file: the sweep file (TOML: a base scenario and the axes).
        client: a ``dask.distributed.Client``: one task per ``batch_size`` runs, on its
            workers. ``None``: in this process on ``jobs`` threads, as ``ppc sweep --jobs``.
        out: the output directory.
        force: as ``ppc sweep --force`` (more than 10,000 runs; a foreign directory is moved
            aside).
        jobs: threads without a client (0: one per core).
        batch_size: runs per Dask task (default: about four tasks per worker thread; 1: one
            task per run).
        controller: a factory (a callable, e.g. your controller's class) returning a fresh
            controller object (see :func:`ppc.run`) for each run, in place of the scenario's
            law. Its calls take the GIL: on ``jobs`` threads the runs' Python parts take
            turns; for parallel Python laws use a ``client`` whose workers are processes
            (``LocalCluster(processes=True)``; the factory is pickled to them). See the README.

    Raises:
        SweepError: the sweep does not validate (nothing runs).
        OutputDirError: ``out`` is refused.
        KeyboardInterrupt: Ctrl-C; the finished runs are published first (marked
            incomplete), as ``ppc sweep`` does.
    """
    plan = _ppc.SweepPlan.load(os.fspath(sweep_file), force)
    target = Path(out) if out is not None else Path(plan.default_out)
    if client is None:
        path, counts, notes = plan.run_local(os.fspath(target), jobs, controller)
        return SweepResult(Path(path), dict(counts), list(notes), list(plan.warnings), 0)
    plan.check_out(os.fspath(target))
    n = len(plan)
    ranges = _ranges(n, batch_size, client)
    spec: Spec = (os.path.abspath(os.fspath(plan.path)), plan.text, plan.force, plan.fingerprint)
    futures = client.map(
        run_range,
        [spec] * len(ranges),
        [a for a, _ in ranges],
        [b for _, b in ranges],
        [controller] * len(ranges),
        pure=False,
    )
    try:
        results = client.gather(futures)
    except KeyboardInterrupt:
        done = [f.result() for f in futures if f.status == "finished"]
        client.cancel(futures)
        # The finished ranges, in run order (futures are in range order).
        plan.publish(
            os.fspath(target), "".join(r for r, _ in done), _total([c for _, c in done], n)
        )
        raise
    counts = _total([c for _, c in results], n)
    path, notes = plan.publish(os.fspath(target), "".join(r for r, _ in results), counts)
    return SweepResult(Path(path), counts, list(notes), list(plan.warnings), len(ranges))
