"""ppc.Simulator: stepping a scenario tick by tick gives ppc.run's run, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

import ppc
from conftest import PAPER


def test_ticks_give_the_rows_and_metrics_of_ppc_run():
    overrides = {"sim.t_end": 0.3}
    ref = ppc.run(PAPER / "delay3.toml", overrides)
    sim = ppc.Simulator(PAPER / "delay3.toml", overrides)
    assert (sim.dof, sim.dt, sim.steps, sim.control_every, sim.record_every) == (2, 1e-4, 3000, 1, 10)
    assert sim.columns == ref.columns and not sim.finished and sim.outcome is None
    assert sim.metrics is None
    rows = []
    ticks = 0
    while True:
        end = sim.tick()
        ticks += 1
        if sim.k % sim.record_every == 0 or end is not None:
            rows.append(sim.row())
        if end is not None:
            break
    assert ticks == 3001 and sim.finished and end == sim.outcome
    assert end["status"] == "completed" and end["steps"] == 3000 and end["t_stop"] == 0.3
    data = np.array(rows)
    for j, name in enumerate(ref.columns):
        assert np.array_equal(data[:, j], ref.trajectory[name]), name
    assert sim.metrics == ref.metrics
    # after the end a tick does nothing and returns the outcome again
    assert sim.tick() == end and sim.k == 3000


def test_the_view_properties_are_the_row():
    sim = ppc.Simulator(set={"sim.t_end": 0.05})
    for _ in range(123):
        assert sim.tick() is None
    v = sim.view()
    assert sim.k == 122 and sim.t == v["t"] == 0.0122
    assert sim.time == pytest.approx(0.0123, abs=1e-15)
    for name in ("q", "qd", "q_ref", "qd_ref", "bound", "u", "f", "d", "d_hat", "z", "sigma"):
        col = "qdot" if name == "qd" else "qdot_ref" if name == "qd_ref" else name
        arr = getattr(sim, name)
        assert arr.dtype == np.float64 and arr.shape == (2,)
        assert list(arr) == [v[f"{col}_1"], v[f"{col}_2"]], name
    assert sim.tau_s == v["tau_s"] == 0.008 and sim.tau_u == v["tau_u"] == 0.008
    assert np.all(np.isfinite(sim.f))
    # the plant has advanced one step beyond the view
    assert not np.array_equal(sim.plant_q, sim.q)
    assert sim.scenario["sim"]["t_end"] == 0.05


def test_run_continues_from_where_the_ticks_stopped():
    a = ppc.Simulator(set={"sim.t_end": 0.2})
    for _ in range(777):
        a.tick()
    out = a.run()
    b = ppc.run(set={"sim.t_end": 0.2})
    assert out["status"] == "completed" and a.metrics == b.metrics
    assert a.run() == out  # a finished run returns its outcome again


def test_a_funnel_violation_ends_the_run_with_its_record():
    # a funnel that closes faster than the arm can follow
    sim = ppc.Simulator(set={"sim.t_end": 2.0, "controller.position_funnel.start": 0.3, "controller.position_funnel.rate": 30.0})
    out = sim.run()
    assert out["status"] == "funnel_violated" and out["t_stop"] < 2.0
    v = out["violation"]
    assert v["joint"] in (1, 2) and v["stage"] in ("position", "velocity") and abs(v["value"]) >= 1.0
    assert sim.metrics["violation"] == v


def test_a_bad_scenario_raises_before_anything_is_built():
    with pytest.raises(ppc.ScenarioError):
        ppc.Simulator({"sim": {"t_end": -1}})
