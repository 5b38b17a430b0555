"""The cost of a Python control law per control call, on top of its own work.

Three timings of the same closed loop (the paper's Delay 1 with ``controller.kind =
"pd_gravity"``, ``sim.t_end`` seconds, a control call every 0.1 ms tick, nothing recorded but
the ends), each the best of ``--repeats``:

- ``builtin``: ``ppc.run`` with the built-in law (Rust);
- ``python``: ``ppc.run(controller=law)`` with a Python law whose ``update`` returns a
  preallocated array (the least a law can do);
- ``own work``: the same ``update`` called from a Python loop, as many times, with the same
  arguments (its own cost, paid by any Python law).

The overhead per control call is ``(python - builtin) / calls - own work / calls``: what the
door costs (the GIL taken per call, the measurement copied into the two reused numpy arrays,
the call, the return value read back), against a Rust law that the built-in run pays for. A
second Python law, ``PdGravity`` (``Model.G`` and numpy), shows the cost of real work.

    python crates/python/bench/bench_law.py [--t-end 10] [--repeats 5]
"""

from __future__ import annotations

import argparse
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


def best(fn, repeats: int) -> float:
    out = []
    for _ in range(repeats):
        start = time.perf_counter_ns()
        fn()
        out.append(time.perf_counter_ns() - start)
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
    builtin = best(lambda: ppc.run(DELAY1, overrides), a.repeats)
    print(f"{calls} control calls per run (Delay 1, t_end = {a.t_end} s)")
    print(f"builtin pd_gravity run        {builtin / 1e6:9.2f} ms")
    for law in (Zero(), PdGravity()):
        name = type(law).__name__
        run = best(lambda: ppc.run(DELAY1, overrides, controller=law), a.repeats)
        own = own_work(law, calls, a.repeats)
        per = (run - builtin) / calls
        print(
            f"python {name:<10} run        {run / 1e6:9.2f} ms: {per:7.0f} ns/call more than "
            f"the built-in; own work {own / calls:6.0f} ns/call; "
            f"overhead {per - own / calls:6.0f} ns/call"
        )


if __name__ == "__main__":
    main()
