"""ppc.sweep on a Dask LocalCluster (1 and 2 workers) and in this process: the same
results.csv as `ppc sweep`, byte for byte; the sweep's errors and the output policy."""

from __future__ import annotations

from pathlib import Path

import pytest

import ppc
from conftest import PAPER, run_cli, skipped

SWEEP = """
base = "{base}"
name = "pytest"
seeds = 2
set = ["sim.t_end=0.2", "noise.position_std=1e-3", "controller.position_funnel.start=0.3"]

[[axis]]
key = "controller.k_position"
values = [[2.0, 0.25], [8.0, 0.25]]

[[axis]]
key = "controller.position_funnel.rate"
values = [3.0, 60.0]

[[axis]]
key = "observer.kind"
values = ["super_twisting", "none"]
"""
RUNS = 2 * 2 * 2 * 2


@pytest.fixture(scope="module")
def sweep_file(tmp_path_factory) -> Path:
    p = tmp_path_factory.mktemp("sweep") / "pytest.toml"
    p.write_text(SWEEP.format(base=PAPER / "delay1.toml"))
    return p


@pytest.fixture(scope="module")
def cli_results(cli, sweep_file, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "out"
    run_cli(cli, "sweep", str(sweep_file), "--out", str(out), "--jobs", "2")
    text = (out / "results.csv").read_text()
    # the statuses this sweep was made to have, in `ppc sweep`'s own file
    assert "completed" in text and "funnel_violated" in text
    assert len(text.splitlines()) == 1 + RUNS
    return out


def dask_client(workers: int):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        skipped("dask.distributed is not installed (pip install 'dask[distributed]')")
    cluster = LocalCluster(
        n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
    )
    return cluster, Client(cluster)


@pytest.mark.parametrize("workers,batch_size", [(1, None), (2, None), (2, 1)])
def test_dask_sweep_writes_the_results_of_ppc_sweep(workers, batch_size, sweep_file, cli_results, tmp_path):
    cluster, client = dask_client(workers)
    try:
        assert len(client.nthreads()) == workers
        r = ppc.sweep(sweep_file, client, tmp_path / "dask", batch_size=batch_size)
    finally:
        client.close()
        cluster.close()
    assert r.out == (tmp_path / "dask").resolve()
    assert r.results_csv.read_bytes() == (cli_results / "results.csv").read_bytes()
    assert (r.out / "sweep.toml").read_bytes() == (cli_results / "sweep.toml").read_bytes()
    assert r.counts["total"] == r.counts["finished"] == RUNS
    assert r.counts["completed"] + r.counts["funnel_violated"] == RUNS
    assert r.tasks == (RUNS if batch_size == 1 else len(range(0, RUNS, -(-RUNS // (4 * workers)))))
    marker = (r.out / ".ppc-output").read_text()
    assert "complete = true" in marker and 'kind = "sweep"' in marker


def test_in_process_sweep_is_ppc_sweep(sweep_file, cli_results, tmp_path):
    r = ppc.sweep(sweep_file, out=tmp_path / "local", jobs=1)
    assert r.results_csv.read_bytes() == (cli_results / "results.csv").read_bytes()
    assert r.tasks == 0 and r.counts["finished"] == RUNS
    pd = pytest.importorskip("pandas")
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and len(df) == RUNS and list(df["run"]) == list(range(RUNS))


def test_a_task_is_a_range_of_rows(sweep_file):
    plan = ppc._ppc.SweepPlan.load(sweep_file)
    assert len(plan) == RUNS and plan.name == "pytest" and plan.header.startswith("run,controller.k_position,")
    whole, counts = plan.rows(0, RUNS)
    parts = [plan.rows(a, min(a + 3, RUNS))[0] for a in range(0, RUNS, 3)]
    assert "".join(parts) == whole and counts["finished"] == RUNS
    # the worker's plan from the text equals the driver's
    again = ppc._ppc.SweepPlan.from_text(plan.text, sweep_file)
    assert again.fingerprint == plan.fingerprint and again.rows(5, 7)[0] == plan.rows(5, 7)[0]
    with pytest.raises(ValueError, match="the sweep has runs 0..16"):
        plan.rows(3, 17)


def test_sweep_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(f'base = "{PAPER / "delay1.toml"}"\n[[axis]]\nkey = "controller.k_postion"\nvalues = [[1, 2]]\n')
    with pytest.raises(ppc.SweepError) as e:
        ppc.sweep(bad, out=tmp_path / "o")
    assert e.value.kind == "axis" and e.value.key == "controller.k_postion"
    assert "k_position" in str(e.value) and isinstance(e.value, ValueError)
    assert not (tmp_path / "o").exists()
    with pytest.raises(ppc.SweepError) as e:
        ppc.sweep(tmp_path / "missing.toml")
    assert e.value.kind == "read"
    nobase = tmp_path / "nobase.toml"
    nobase.write_text('base = "nowhere.toml"\n')
    with pytest.raises(ppc.SweepError) as e:
        ppc.sweep(nobase)
    assert e.value.kind == "base" and "nowhere.toml" in str(e.value)


def test_the_output_policy_holds_for_dask_sweeps(sweep_file, tmp_path):
    target = tmp_path / "mine"
    target.mkdir()
    (target / "keep.txt").write_text("mine")

    class NoClient:
        def map(self, *a, **k):  # never reached: the directory is refused first
            raise AssertionError("ran")

    with pytest.raises(ppc.OutputDirError, match="keep.txt"):
        ppc.sweep(sweep_file, NoClient(), target)
    with pytest.raises(ppc.OutputDirError, match="keep.txt"):
        ppc.sweep(sweep_file, None, target)
    assert (target / "keep.txt").read_text() == "mine"
