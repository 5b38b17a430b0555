"""Long calls release the GIL, and Ctrl-C stops them within a bounded time."""

from __future__ import annotations

import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

import ppc
from conftest import PAPER

#: A run long enough to watch (tens of thousands of ticks; nothing recorded but the ends).
LONG = {"sim.t_end": 40.0, "sim.record_every": 1000000}


@pytest.mark.parametrize("which", ["run", "simulator"])
def test_other_python_threads_run_during_a_long_call(which):
    span = {}

    def work():
        span["start"] = time.perf_counter()
        if which == "run":
            span["status"] = ppc.run(set=LONG).status
        else:
            span["status"] = ppc.Simulator(set=LONG).run()["status"]
        span["end"] = time.perf_counter()

    th = threading.Thread(target=work)
    th.start()
    stamps = []
    while th.is_alive():
        stamps.append(time.perf_counter())
    th.join()
    assert span["status"] == "completed"
    start, end = span["start"], span["end"]
    inside = [start] + [s for s in stamps if start < s < end] + [end]
    longest = max(b - a for a, b in zip(inside, inside[1:]))
    # Holding the GIL for the run would stop this thread for all of it.
    assert end - start > 0.1, "the run was too short to tell"
    assert longest < (end - start) / 5, (longest, end - start, len(inside))


def test_concurrent_runs_give_the_runs_of_one_thread():
    overrides = {"sim.t_end": 2.0}
    alone = ppc.run(PAPER / "delay3.toml", overrides).metrics
    results = [None, None]

    def work(i):
        results[i] = ppc.run(PAPER / "delay3.toml", overrides).metrics

    threads = [threading.Thread(target=work, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [alone, alone]


SCRIPT = r"""
import os, signal, sys, threading, time
import ppc
which = sys.argv[1]
fired = []
def fire():
    fired.append(time.perf_counter())
    os.kill(os.getpid(), signal.SIGINT)
threading.Timer(0.5, fire).start()
long = {"sim.t_end": 2000.0, "sim.record_every": 1000000}
sim = None
try:
    if which == "run":
        ppc.run(set=long)
    elif which == "simulator":
        sim = ppc.Simulator(set=long)
        sim.run()
    else:
        ppc.sweep(sys.argv[2], out=sys.argv[3], jobs=1)
except KeyboardInterrupt:
    latency = time.perf_counter() - fired[0]
    extra = "" if sim is None else f" {sim.t} {sim.finished} {sim.tick() is None}"
    print(f"interrupted {latency}{extra}")
    sys.exit(0)
print("not interrupted")
sys.exit(1)
"""


def interrupted(*args: str) -> list:
    r = subprocess.run([sys.executable, "-c", SCRIPT, *args], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    words = r.stdout.split()
    assert words[0] == "interrupted", r.stdout
    # The work stops at its next check (4096 ticks) after the next poll (20 ms).
    assert float(words[1]) < 1.0, r.stdout
    return words[2:]


def test_ctrl_c_interrupts_a_run():
    assert interrupted("run") == []


def test_ctrl_c_interrupts_a_simulator_which_can_go_on():
    t, finished, ticks = interrupted("simulator")
    assert 0.0 < float(t) < 2000.0 and finished == "False" and ticks == "True"


def test_ctrl_c_publishes_the_finished_runs_of_a_sweep(tmp_path):
    sweep = tmp_path / "long.toml"
    sweep.write_text(
        f'base = "{PAPER / "delay1.toml"}"\nset = ["sim.t_end=2"]\n'
        "[[axis]]\nkey = \"noise.seed\"\nrange = { start = 0, stop = 199, step = 1 }\n"
    )
    out = tmp_path / "out"
    interrupted("sweep", str(sweep), str(out))
    rows = (out / "results.csv").read_text().splitlines()
    assert 1 <= len(rows) - 1 < 200, len(rows)
    assert [int(r.split(",")[0]) for r in rows[1:]] == sorted(int(r.split(",")[0]) for r in rows[1:])
    assert "complete = false" in (out / ".ppc-output").read_text()
    assert Path(out / "sweep.toml").is_file()
