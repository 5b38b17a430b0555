"""The cost of one ``ppc.Controller.update`` call from Python, against the Rust step.

The same update as ``cargo bench -p ppc-sim -- controller_update`` (the paper's PPC under
Delay 3: ``t = k 1e-4``, ``stamp = t - 0.004 (1 + sin(pi t))``, ``q = (0, 0.25)``,
``qd = 0``), called from a Python loop over precomputed times, timed with
``time.perf_counter_ns``; the loop's own cost (the same loop calling nothing) is subtracted.

    python crates/python/bench/bench_update.py [--calls 200000] [--repeats 7]

Prints ns per call (best and median of the repeats) for: ``update`` alone; ``update`` and
reading ``command`` (a new numpy array); ``update`` and ``command_into(u)`` (into a
preallocated array, no allocation); a Python-to-Rust call that does nothing
(``ppc._ppc.code_name(0)``), the floor of any binding call; ``Observer.update``.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

import numpy as np

import ppc

DELAY3 = Path(__file__).resolve().parents[3] / "scenarios" / "paper" / "delay3.toml"


#: Updates per activation: the fixed measurement stays inside the funnels for the first
#: 9,882 updates (then the open loop leaves them), so every timed update is a full one.
BLOCK = 5000


def timed(fn, blocks: int, repeats: int) -> list:
    """ns per call of `fn(blocks)` (which makes `blocks * BLOCK` calls), one per repeat."""
    out = []
    for _ in range(repeats):
        start = time.perf_counter_ns()
        fn(blocks)
        out.append((time.perf_counter_ns() - start) / (blocks * BLOCK))
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--calls", type=int, default=200_000)
    p.add_argument("--repeats", type=int, default=7)
    a = p.parse_args()
    blocks, r = max(1, a.calls // BLOCK), a.repeats
    ts = [k * 1e-4 for k in range(BLOCK)]
    stamps = [t - 0.004 * (1.0 + math.sin(math.pi * t)) for t in ts]
    pairs = list(zip(ts, stamps))
    q, qd = np.array([0.0, 0.25]), np.zeros(2)
    f = np.array([1.0, 0.5])
    c = ppc.Controller(DELAY3)
    o = ppc.Observer(DELAY3)

    def empty(blocks):
        for _ in range(blocks):
            c.activate()
            for t, stamp in pairs:
                pass

    def update(blocks):
        up = c.update
        for _ in range(blocks):
            c.activate()
            for t, stamp in pairs:
                up(t, stamp, q, qd)

    def update_command(blocks):
        up = c.update
        for _ in range(blocks):
            c.activate()
            for t, stamp in pairs:
                up(t, stamp, q, qd)
                c.command

    def update_command_into(blocks):
        up, into = c.update, c.command_into
        u = np.empty(2)
        for _ in range(blocks):
            c.activate()
            for t, stamp in pairs:
                up(t, stamp, q, qd)
                into(u)

    def noop(blocks):
        name = ppc._ppc.code_name
        for _ in range(blocks):
            for _ in pairs:
                name(0)

    def observer(blocks):
        up = o.update
        for _ in range(blocks):
            o.activate()
            for t, _ in pairs:
                up(t, q, qd, f)

    # every timed update is a full one
    c.activate()
    assert all(c.update(t, s, q, qd).ok for t, s in pairs)
    o.activate()
    assert all(o.update(t, q, qd, f).ok for t, _ in pairs)
    base = min(timed(empty, blocks, r))
    print(f"ppc {ppc.__version__}, {blocks * BLOCK} calls x {r} repeats, loop overhead {base:.0f} ns subtracted")
    for label, fn in [
        ("Controller.update", update),
        ("Controller.update + .command", update_command),
        ("Controller.update + .command_into(u)", update_command_into),
        ("no-op binding call (code_name)", noop),
        ("Observer.update", observer),
    ]:
        s = [x - base for x in timed(fn, blocks, r)]
        print(f"{label:38s} best {min(s):7.0f} ns   median {statistics.median(s):7.0f} ns per call")


if __name__ == "__main__":
    main()
