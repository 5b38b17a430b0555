"""ppc.run, ppc.check, ppc.check_toml, RunResult and the scenario errors, against the CLI."""

from __future__ import annotations

import pickle
import sys
from pathlib import Path

import numpy as np
import pytest

import ppc
from conftest import PAPER, SHORT, read_csv, run_cli, skipped

try:
    import tomllib
except ImportError:  # Python < 3.11
    tomllib = None  # type: ignore[assignment]


def test_run_builtin_short_scenario():
    r = ppc.run(set=SHORT)
    m = r.metrics
    assert m["scenario"] == "paper-delay1" and m["status"] == "completed" == r.status
    assert m["steps"] == 5000 and m["t_stop"] == 0.5 and m["violation"] is None
    assert list(r.trajectory) == ppc.column_names(2) == r.columns
    t = r.trajectory["t"]
    # every 10th tick (sim.record_every) from 0 to t_end, the last included
    assert len(t) == 501 and t[0] == 0.0 and t[-1] == 0.5
    assert np.allclose(np.diff(t), 1e-3, rtol=0, atol=1e-15)
    for name, col in r.trajectory.items():
        assert col.dtype == np.float64 and col.flags["C_CONTIGUOUS"], name
    # e_i = q_i - q_ref_i, exactly as the recorder writes it
    assert np.array_equal(r.trajectory["e_1"], r.trajectory["q_1"] - r.trajectory["q_ref_1"])
    # the metrics fold every tick, the trajectory a tenth of them: its extrema are below
    for i, joint in enumerate(m["joints"], start=1):
        assert np.max(np.abs(r.trajectory[f"u_{i}"])) <= joint["max_abs_command"]
        assert np.max(np.abs(r.trajectory[f"e_{i}"])) <= joint["max_abs_error"]
        assert joint["max_error_over_bound"] < 1.0
    assert r.scenario["sim"]["t_end"] == 0.5 and r.out is None


def test_a_diverged_run_has_its_metrics_up_to_the_violation_and_says_so():
    # the clamp with the old margin 1 - 1e-9 diverges after joint 2's error reached its funnel
    r = ppc.run(PAPER / "delay1-step.toml", {"controller.clamp_at": 0.999999999})
    m, u = r.metrics, r.metrics["until_violation"]
    assert r.status == "diverged" and u["by"] == "true_error" and u["joint"] == 2
    assert u["t"] == m["joints"][1]["bound_exceeded_at"] < m["violation"]["t"] < m["t_stop"]
    assert r.summary == m["summary"]
    assert r.summary.startswith(f"diverged at t = {m['t_stop']} s; metrics up to the violation at t = {u['t']} s")
    assert "summary=" in repr(r)
    for before, whole in zip(u["joints"], m["joints"]):
        assert before["rmse"] < 1.0 and before["max_abs_command"] < 100.0
        assert whole["rmse"] is None or whole["rmse"] > 1e6
    # a run inside its funnel has none
    inside = ppc.run(set=SHORT)
    assert inside.metrics["until_violation"] is None
    assert inside.summary == "completed at t = 0.5 s; metrics over the whole run"


def test_run_out_writes_the_files_of_ppc_run_byte_for_byte(cli, tmp_path, paper_delay1):
    ours = ppc.run(paper_delay1, SHORT, out=tmp_path / "py")
    assert ours.out == (tmp_path / "py").resolve()
    run_cli(cli, "run", str(paper_delay1), "--set", "sim.t_end=0.5", "--no-plots", "--out", str(tmp_path / "cli"))
    for name in ("trajectory.csv", "metrics.json", "scenario.toml"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    marker = (tmp_path / "py" / ".ppc-output").read_text()
    assert "complete = true" in marker and 'kind = "run"' in marker
    # the arrays are the file's numbers, bit for bit
    csv = read_csv(tmp_path / "cli" / "trajectory.csv")
    for name, col in ours.trajectory.items():
        assert np.array_equal(col, csv[name]), name


def test_a_dict_scenario_runs_as_its_file(paper_delay1):
    if tomllib is None:
        skipped("tomllib needs Python 3.11 (pip install tomli for older Pythons)")
    as_dict = tomllib.loads(paper_delay1.read_text())
    a = ppc.run(as_dict, SHORT)
    b = ppc.run(paper_delay1, SHORT)
    assert a.metrics == b.metrics
    assert all(np.array_equal(a.trajectory[c], b.trajectory[c]) for c in a.columns)


def test_check_resolves_every_default_and_round_trips(cli, paper_delay1):
    minimal = {"name": "tiny", "sim": {"t_end": 0.2}}
    resolved = ppc.check(minimal)
    assert resolved["name"] == "tiny"
    # defaults filled in: the paper's gains, funnels and observer
    assert resolved["controller"]["k_position"] == [2.0, 0.25]
    assert resolved["observer"]["kind"] == "super_twisting"
    assert ppc.check(resolved) == resolved
    assert ppc.run(resolved).metrics == ppc.run(minimal).metrics
    # the TOML text is what `ppc check` prints (between its comment lines)
    printed = run_cli(cli, "check", str(paper_delay1), "--set", "sim.t_end=0.5").stdout
    body = "".join(line + "\n" for line in printed.splitlines() if not line.startswith("#"))
    assert ppc.check_toml(paper_delay1, SHORT) == body


def test_overrides_as_dict_or_list_are_the_same():
    a = ppc.check(set={"sim.t_end": 0.3, "controller.k_position": [3, 0.25], "observer.kind": "none"})
    b = ppc.check(set=["sim.t_end=0.3", "controller.k_position=[3,0.25]", "observer.kind=none"])
    assert a == b
    assert a["controller"]["k_position"] == [3.0, 0.25] and a["observer"]["kind"] == "none"
    # a table value becomes an inline table
    c = ppc.check(set={"controller.position_funnel": {"start": 1.5, "end": 0.1, "rate": 2.0}})
    assert c["controller"]["position_funnel"] == {"start": 1.5, "end": 0.1, "rate": 2.0}
    # a string with quotes, a backslash and a newline stays one override line
    text = 'a "quoted" \\ word\nand a second line'
    assert ppc.check(set={"description": text})["description"] == text
    # numpy values are accepted as their Python values
    d = ppc.check(set={"controller.k_position": np.array([3.0, 0.25]), "sim.record_every": np.int64(5)})
    assert d["controller"]["k_position"] == [3.0, 0.25] and d["sim"]["record_every"] == 5


def test_a_bad_key_has_the_cli_message_and_fix(cli, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[controller]\nk_postion = [2, 0.25]\n")
    r = __import__("subprocess").run([str(cli), "run", str(bad), "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert r.returncode == 2
    with pytest.raises(ppc.ScenarioError) as e:
        ppc.run(bad)
    assert r.stderr.strip() == "error: " + str(e.value)
    assert e.value.kind == "invalid" and e.value.file == str(bad)
    [p] = e.value.problems
    assert p.key == "controller.k_postion" and p.location == "line 2"
    assert p.fix is not None and "did you mean `k_position`" in p.fix
    # the same scenario as a dict: the same key, message and fix, without a line number
    with pytest.raises(ppc.ScenarioError) as d:
        ppc.check({"controller": {"k_postion": [2, 0.25]}})
    [q] = d.value.problems
    assert (q.key, q.message, q.fix, q.location) == (p.key, p.message, p.fix, None)
    assert d.value.file == "<dict>" and isinstance(d.value, ValueError)
    # the same key as an override
    with pytest.raises(ppc.ScenarioError) as s:
        ppc.check(set={"controller.k_postion": [2, 0.25]})
    assert s.value.problems[0].location == "set by --set"


def test_bad_values_name_the_key_the_value_and_a_fix():
    with pytest.raises(ppc.ScenarioError) as e:
        ppc.check({"sim": {"dt": "fast"}})
    [p] = e.value.problems
    assert p.key == "sim.dt" and "invalid type" in p.message and p.fix and "number" in p.fix
    with pytest.raises(ppc.ScenarioError) as e:
        ppc.check({"sim": {"dt": -1e-4}})
    keys = {p.key: p for p in e.value.problems}
    assert "sim.dt" in keys and keys["sim.dt"].value == "-1e-4", e.value
    with pytest.raises(ppc.ScenarioError) as e:
        ppc.check({"controller": {"k_position": [2.0, -1.0]}})
    assert any(p.key.startswith("controller.k_position") and p.value == "-1" for p in e.value.problems), e.value
    # every problem at once
    with pytest.raises(ppc.ScenarioError) as e:
        ppc.check({"sim": {"dt": -1e-4}, "controller": {"k_velocity": [0.0, 10.0]}})
    assert len(e.value.problems) >= 2


def test_python_values_that_are_not_toml_are_type_errors():
    with pytest.raises(TypeError, match=r"`sim.t_end` is None: TOML has no null"):
        ppc.check({"sim": {"t_end": None}})
    with pytest.raises(TypeError, match="not a str"):
        ppc.check({"sim": {1: 2}})
    with pytest.raises(TypeError, match=r"`sim.t_end` is a object"):
        ppc.check({"sim": {"t_end": object()}})
    with pytest.raises(TypeError, match="expected None .*, a path or a dict"):
        ppc.check(42)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="not one string"):
        ppc.check(set="sim.t_end=1")  # type: ignore[arg-type]


def test_malformed_overrides_files_and_syntax(tmp_path):
    with pytest.raises(ppc.ScenarioError) as e:
        ppc.check(set=["sim.t_end"])
    assert e.value.kind == "override" and "KEY=VALUE" in str(e.value)
    with pytest.raises(ppc.ScenarioError) as e:
        ppc.check(tmp_path / "missing.toml")
    assert e.value.kind == "read" and "missing.toml" in str(e.value)
    broken = tmp_path / "broken.toml"
    broken.write_text("[sim]\nt_end = = 3\n")
    with pytest.raises(ppc.ScenarioError) as e:
        ppc.check(broken)
    assert (e.value.kind, e.value.line, e.value.column) == ("syntax", 2, 9)


def test_the_output_directory_policy(tmp_path):
    target = tmp_path / "mine"
    target.mkdir()
    (target / "notes.txt").write_text("my own file")
    with pytest.raises(ppc.OutputDirError, match="notes.txt"):
        ppc.run(set={"sim.t_end": 0.01}, out=target)
    assert (target / "notes.txt").read_text() == "my own file"
    r = ppc.run(set={"sim.t_end": 0.01}, out=target, force=True)
    assert (target / "metrics.json").is_file()
    assert any("moved to" in n for n in r.notes)
    moved = list(tmp_path.glob("mine.replaced-*"))
    assert len(moved) == 1 and (moved[0] / "notes.txt").read_text() == "my own file"
    # an earlier output of ours is replaced whole without force
    ppc.run(set={"sim.t_end": 0.02}, out=target)
    assert ppc.run(target / "scenario.toml").metrics["t_end"] == 0.02


def test_to_pandas_and_its_import_error(monkeypatch):
    r = ppc.run(set={"sim.t_end": 0.05})
    pd = pytest.importorskip("pandas")
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == r.columns
    assert np.array_equal(df["u_1"].to_numpy(), r.trajectory["u_1"])
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="pip install pandas"):
        r.to_pandas()


def test_errors_pickle_with_their_attributes():
    with pytest.raises(ppc.ScenarioError) as e:
        ppc.check({"controller": {"k_postion": 1}})
    back = pickle.loads(pickle.dumps(e.value))
    assert type(back) is ppc.ScenarioError and str(back) == str(e.value)
    assert back.problems == e.value.problems and back.file == "<dict>"


def test_column_names():
    names = ppc.column_names(3)
    assert len(names) == 1 + 14 * 3 + 2 and names[:4] == ["t", "q_1", "q_2", "q_3"]
    assert names[-2:] == ["tau_s", "tau_u"] and "d_hat_3" in names
    assert Path(PAPER / "delay1.toml").is_file()
