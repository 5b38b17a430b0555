"""The time of a 1,000-run sweep (``sweep1000.toml``: 0.2 s runs of the paper's Delay 1) on
Dask with 1 and 2 workers, against ``ppc sweep --jobs 1/2`` and ``ppc.sweep`` in process.

    python crates/python/bench/bench_sweep.py [--ppc target/release/ppc] [--repeats 3]

Every configuration writes ``results.csv``; the script checks that they are byte-identical
to ``ppc sweep``'s. Dask: a ``LocalCluster`` of worker processes with one thread each,
started before the clock starts (its start-up time is printed apart); the default batches
(about four tasks per worker) and one task per run (``batch_size=1``). Wall times, best and
median of the repeats.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import ppc

HERE = Path(__file__).resolve().parent
SWEEP = HERE / "sweep1000.toml"
REPO = HERE.parents[2]


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--ppc", default=str(REPO / "target" / "release" / "ppc"), help="the CLI binary")
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="ppc-bench-"))
    rows = []
    reference = None

    def measure(label, fn, out_name):
        nonlocal reference
        times = []
        for i in range(a.repeats):
            out = tmp / f"{out_name}-{i}"
            start = time.perf_counter()
            fn(out)
            times.append(time.perf_counter() - start)
            data = (out / "results.csv").read_bytes()
            if reference is None:
                reference = data
            assert data == reference, f"{label}: results.csv differs"
            shutil.rmtree(out)
        rows.append((label, min(times), statistics.median(times)))
        print(f"{label:44s} best {min(times):6.2f} s   median {statistics.median(times):6.2f} s", flush=True)

    for jobs in (1, 2):
        measure(
            f"ppc sweep --jobs {jobs}",
            lambda out, j=jobs: subprocess.run([a.ppc, "sweep", str(SWEEP), "--out", str(out), "--jobs", str(j)], check=True, capture_output=True),
            f"cli{jobs}",
        )
    for jobs in (1, 2):
        measure(f"ppc.sweep(client=None, jobs={jobs})", lambda out, j=jobs: ppc.sweep(SWEEP, out=out, jobs=j), f"local{jobs}")
    from dask.distributed import Client, LocalCluster

    for workers in (1, 2):
        started = time.perf_counter()
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
        print(f"LocalCluster({workers} workers) started in {time.perf_counter() - started:.2f} s", flush=True)
        try:
            for batch in (None, 1):
                label = f"Dask, {workers} worker(s), " + ("default batches" if batch is None else "one task per run")
                measure(label, lambda out, c=client, b=batch: ppc.sweep(SWEEP, c, out, batch_size=b), f"dask{workers}{batch}")
        finally:
            client.close()
            cluster.close()
    shutil.rmtree(tmp)
    print("every results.csv byte-identical to ppc sweep's")


if __name__ == "__main__":
    main()
