"""The cost of a Python control law per control call, on top of its own work.

Three timings of the same closed loop (the paper's Delay 1 with ``controller.kind =
"pd_gravity"``, ``sim.t_end`` seconds, a control call every 0.1 ms tick, nothing recorded but
the ends), each the best of ``--repeats``:

- ``builtin``: ``ppc.run`` with the built-in law (Rust);
- ``python``: ``ppc.run(controller=law)`` with a Python law whose ``update`` returns a
  preallocated array (the least a law can do);
- ``own work``: the same ``update`` called from a Python loop, as many times, with the same
  arguments (its own cost, paid by any Python law).

Times are the process's CPU time (all its threads), the sweeps' the wall clock. The overhead
per control call is ``(python - builtin) / calls - own work / calls``: what the door costs (the GIL taken per call, the measurement copied into the two reused numpy arrays,
the call, the return value read back), against a Rust law that the built-in run pays for
(so it is understated by the built-in law's own cost, tens of ns: ``cargo bench -p ppc-sim
--bench law``). A
second Python law, ``PdGravity`` (``Model.G`` and numpy), shows the cost of real work.

With ``--sweep N``, also a sweep of ``N`` such runs (``delay.state.offset`` from 0 to 8 ms)
with the ``PdGravity`` factory: in this process on 1 and 2 threads (``jobs``), and on a Dask
``LocalCluster`` of 2 worker processes (its start-up excluded), beside the built-in law's
sweep on 1 and 2 threads: what the GIL does to parallel Python laws.

    python crates/python/bench/bench_law.py [--t-end 10] [--repeats 5] [--sweep 8]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np

import ppc

DELAY1 = Path(__file__).resolve().parents[3] / "scenarios" / "paper" / "delay1.toml"


class Zero:
    """The least a law can do: one preallocated array back."""

    def __init__(self) -> None:
        self.u = np.zeros(2)

    def update(self, t, stamp, q, qd):
        return self.u


class PdGravity:
    """The built-in pd_gravity in Python (bit for bit: tests/test_controller.py)."""

    reference = "t"

    def __init__(self) -> None:
        self.model = ppc.Model.from_scenario(DELAY1, which="nominal")

    def update(self, t, stamp, q, qd, q_ref, qd_ref, qdd_ref):
        return self.model.G(q) - 100.0 * (q - q_ref) - 20.0 * (qd - qd_ref)


def best(fn, repeats: int, clock=time.process_time_ns) -> float:
    """The least time of `repeats` calls of `fn`, by `clock` (default the process's CPU time,
    all its threads: less disturbed by the machine's other work than the wall clock)."""
    out = []
    for _ in range(repeats):
        start = clock()
        fn()
        out.append(clock() - start)
    return min(out)


def own_work(law, calls: int, repeats: int) -> float:
    """ns of `calls` direct calls of `law.update` with arrays like the run's."""
    q, qd = np.array([0.1, 0.2]), np.array([0.0, 0.1])
    refs = (np.array([0.0, 0.26]), np.zeros(2), np.zeros(2))
    args = (q, qd) + (refs if getattr(law, "reference", None) else ())
    up = law.update

    def loop():
        for k in range(calls):
            up(k * 1e-4, k * 1e-4 - 0.008, *args)

    return best(loop, repeats)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--t-end", type=float, default=10.0)
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--sweep", type=int, default=0, help="runs of the sweep benchmark (0: none)")
    a = p.parse_args()
    overrides = {
        "sim.t_end": a.t_end,
        "controller.kind": "pd_gravity",
        "sim.record_every": 10**9,
    }
    seen: list = []

    class Counting(Zero):
        def update(self, t, stamp, q, qd):
            seen.append(t)
            return self.u

    ppc.run(DELAY1, overrides, controller=Counting())
    calls = len(seen)
    wall = time.perf_counter_ns
    builtin = best(lambda: ppc.run(DELAY1, overrides), a.repeats)
    builtin_wall = best(lambda: ppc.run(DELAY1, overrides), a.repeats, wall)
    print(f"{calls} control calls per run (Delay 1, t_end = {a.t_end} s; "
          f"load average {os.getloadavg()[0]:.1f})")
    print(f"builtin pd_gravity run  CPU {builtin / 1e6:8.2f} ms  (wall {builtin_wall / 1e6:8.2f} ms)")
    for law in (Zero(), PdGravity()):
        name = type(law).__name__
        run = best(lambda: ppc.run(DELAY1, overrides, controller=law), a.repeats)
        run_wall = best(lambda: ppc.run(DELAY1, overrides, controller=law), a.repeats, wall)
        own = own_work(law, calls, a.repeats)
        per = (run - builtin) / calls
        per_wall = (run_wall - builtin_wall) / calls
        print(
            f"python {name:<10}       CPU {run / 1e6:8.2f} ms  (wall {run_wall / 1e6:8.2f} ms): "
            f"{per:6.0f} ns/call more than the built-in (wall {per_wall:6.0f}); own work "
            f"{own / calls:6.0f} ns/call; overhead {per - own / calls:6.0f} ns/call"
        )
    if a.sweep:
        sweeps(a.sweep, a.t_end, a.repeats)


SWEEP = """
name = "bench-law"
base = "{base}"
set = ["sim.t_end={t_end}", "controller.kind=pd_gravity", "sim.record_every=1000000000"]

[[axis]]
key = "delay.state.offset"
values = [{values}]
"""


def sweeps(n: int, t_end: float, repeats: int) -> None:
    values = ", ".join(str(0.008 * i / max(1, n - 1)) for i in range(n))
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "sweep.toml"
        f.write_text(SWEEP.format(base=DELAY1.as_posix(), t_end=t_end, values=values))
        k = iter(range(10**6))

        def out() -> Path:
            return Path(d) / f"out{next(k)}"

        print(f"sweep of {n} runs of {t_end} s (load average {os.getloadavg()[0]:.1f})")
        for jobs in (1, 2):
            wall = time.perf_counter_ns
            b = best(lambda: ppc.sweep(f, out=out(), jobs=jobs), repeats, wall)
            p = best(
                lambda: ppc.sweep(f, out=out(), jobs=jobs, controller=PdGravity), repeats, wall
            )
            print(f"  jobs={jobs}: built-in law {b / 1e9:6.2f} s; Python PdGravity {p / 1e9:6.2f} s")
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            print("  SKIPPED: Dask (pip install 'dask[distributed]')")
            return
        cluster = LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
        try:
            # the workers' first task imports ppc: warm them up first
            ppc.sweep(f, client, out(), controller=PdGravity, batch_size=1)
            p = best(
                lambda: ppc.sweep(f, client, out(), controller=PdGravity, batch_size=1),
                repeats,
                time.perf_counter_ns,
            )
        finally:
            client.close()
            cluster.close()
        print(f"  Dask, 2 worker processes: Python PdGravity {p / 1e9:6.2f} s")


if __name__ == "__main__":
    main()
