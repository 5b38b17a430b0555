"""Your own control law from Python (``controller=``): a Python PD + gravity gives the built-in
``pd_gravity`` run bit for bit; exceptions, bad return values, NaN and KeyboardInterrupt are
statuses or the Ctrl-C path, never a crash; sweeps and margin searches take a factory."""

from __future__ import annotations

import math
import signal
from pathlib import Path

import numpy as np
import pytest

import ppc
from conftest import PAPER, read_csv, run_cli

#: Delay 1, one second, as the C plugin's test of the same law (crates/cli/tests/it/plugin.rs).
SCENARIO = PAPER / "delay1.toml"
SHORT = {"sim.t_end": 1.0}
#: The built-in law it is compared with (its default gains, kp = 100, kd = 20).
BUILTIN = {"sim.t_end": 1.0, "controller.kind": "pd_gravity"}
KP, KD = 100.0, 20.0


class PdGravity:
    """u = G(q) - kp (q - q_d(t)) - kd (qd - qd_d(t)), G of the scenario's nominal model, the
    reference handed in by ppc (``reference = "t"``): the built-in pd_gravity's expression."""

    reference = "t"

    def __init__(self, scenario=SCENARIO, kp=KP, kd=KD):
        self.model = ppc.Model.from_scenario(scenario, which="nominal")
        self.kp, self.kd = kp, kd
        self.resets = 0

    def reset(self):
        self.resets += 1

    def update(self, t, stamp, q, qd, q_ref, qd_ref, qdd_ref):
        return self.model.G(q) - self.kp * (q - q_ref) - self.kd * (qd - qd_ref)


class PdGravityOwnReference:
    """The same law with the four-argument ``update``: the reference computed here from the
    scenario's ``[reference]`` table, as ppc evaluates it (x = c + a sin(w t + p), x' =
    a w cos(w t + p), w = 2 pi f)."""

    name = "pd-gravity-in-python"

    def __init__(self, scenario=SCENARIO):
        s = ppc.check(scenario)
        r = s["reference"]
        self.a, self.p, self.c = r["amplitude"], r["phase"], r["offset"]
        self.w = [math.tau * f for f in r["frequency_hz"]]
        self.model = ppc.Model.from_scenario(scenario, which="nominal")

    def update(self, t, stamp, q, qd):
        g = self.model.G(q)
        u = []
        for i in range(len(q)):
            x = self.w[i] * t + self.p[i]
            q_ref = self.c[i] + self.a[i] * math.sin(x)
            qd_ref = self.a[i] * self.w[i] * math.cos(x)
            u.append(g[i] - KP * (q[i] - q_ref) - KD * (qd[i] - qd_ref))
        return u


def test_a_python_pd_gravity_gives_the_built_in_trajectory_bit_for_bit(tmp_path):
    law = PdGravity()
    mine = ppc.run(SCENARIO, SHORT, controller=law, out=tmp_path / "mine")
    builtin = ppc.run(SCENARIO, BUILTIN, out=tmp_path / "builtin")
    assert mine.status == builtin.status == "completed"
    a = (tmp_path / "mine" / "trajectory.csv").read_bytes()
    b = (tmp_path / "builtin" / "trajectory.csv").read_bytes()
    assert len(a) > 10_000 and a == b
    # the same certificate and metrics, the law's name where the built-in's is
    assert mine.metrics["joints"] == builtin.metrics["joints"]
    assert mine.scenario["controller"]["kind"] == "user"
    assert mine.scenario["controller"]["law"] == "PdGravity"
    assert law.resets >= 1
    # and in memory, without out=
    again = ppc.run(SCENARIO, SHORT, controller=PdGravity())
    for c in builtin.columns:
        assert np.array_equal(again.trajectory[c], builtin.trajectory[c]), c


RANDOM_LINK = {
    "delay.state": {
        "kind": "random", "delay": 0.004, "jitter": 0.002, "distribution": "pareto",
        "loss": 0.05, "reorder": 0.05,
    },
    "delay.input": {"kind": "random", "delay": 0.003, "jitter": 0.001, "loss": 0.1, "bound": 0.015},
    "sim.control_period": 0.001,
}


@pytest.mark.parametrize(
    "scenario, extra",
    [(PAPER / "delay3.toml", {}), (PAPER / "delay1.toml", RANDOM_LINK)],
    ids=["delay3-time-varying", "random-lossy-link"],
)
def test_bit_for_bit_under_time_varying_delays_and_a_random_lossy_link(scenario, extra):
    mine = ppc.run(scenario, {**SHORT, **extra}, controller=PdGravity(scenario))
    builtin = ppc.run(scenario, {**BUILTIN, **extra})
    assert mine.status == builtin.status
    for c in builtin.columns:
        assert np.array_equal(mine.trajectory[c], builtin.trajectory[c]), c
    assert mine.metrics.get("link") == builtin.metrics.get("link")
    assert mine.metrics["input_delay"] == builtin.metrics["input_delay"]
    if extra:
        assert builtin.metrics["link"]["state"]["lost"] > 0, builtin.metrics["link"]


def test_the_four_argument_update_with_its_own_reference_is_bit_for_bit_too(tmp_path):
    mine = ppc.run(SCENARIO, SHORT, controller=PdGravityOwnReference())
    builtin = ppc.run(SCENARIO, BUILTIN)
    assert mine.status == "completed"
    for c in builtin.columns:
        assert np.array_equal(mine.trajectory[c], builtin.trajectory[c]), c
    assert mine.scenario["controller"]["law"] == "pd-gravity-in-python"


def test_the_published_run_is_ppc_runs_with_plots_and_the_cli_agrees(tmp_path, cli):
    ppc.run(SCENARIO, SHORT, controller=PdGravity(), out=tmp_path / "mine", plots=True)
    names = {p.name for p in (tmp_path / "mine").iterdir()}
    assert {"trajectory.csv", "metrics.json", "scenario.toml"} <= names
    assert any(n.endswith(".png") for n in names) and any(n.endswith(".svg") for n in names)
    run_cli(
        cli, "run", str(SCENARIO), "--out", str(tmp_path / "cli"), "--no-plots",
        "--set", "sim.t_end=1", "--set", "controller.kind=pd_gravity",
    )
    a = read_csv(tmp_path / "mine" / "trajectory.csv")
    b = read_csv(tmp_path / "cli" / "trajectory.csv")
    assert all(np.array_equal(a[c], b[c]) for c in b)


def test_the_simulator_steps_a_python_law_tick_by_tick_as_the_run():
    sim = ppc.Simulator(SCENARIO, SHORT, controller=PdGravity())
    ref = ppc.Simulator(SCENARIO, BUILTIN)
    while not sim.finished:
        sim.tick()
        ref.tick()
        assert np.array_equal(sim.row(), ref.row())
    assert sim.outcome == ref.outcome and sim.outcome["status"] == "completed"


def test_the_measurement_is_the_delayed_one():
    seen = []

    class Recorder:
        def update(self, t, stamp, q, qd):
            seen.append((t, stamp, q.copy(), qd.copy()))
            return np.zeros(2)

    ppc.run(SCENARIO, {"sim.t_end": 0.1}, controller=Recorder())
    # Delay 1: tau_s = 8 ms (read in the pre-history q = qd = 0 before t = 8 ms); a control
    # instant every tick, dt = 0.1 ms
    ts = np.array([s[0] for s in seen])
    stamps = np.array([s[1] for s in seen])
    assert len(seen) == 1001 and np.allclose(np.diff(ts), 1e-4, rtol=0, atol=1e-12)
    assert np.allclose(ts - stamps, 0.008, rtol=0, atol=1e-12)
    assert all(s[2].shape == (2,) and s[2].dtype == np.float64 for s in seen)
    assert all(np.all(s[2] == 0.0) and np.all(s[3] == 0.0) for s in seen if s[1] < 0)
    # q(stamp) is the true q of 8 ms (80 ticks) earlier: the same loop, stepped here
    sim = ppc.Simulator(SCENARIO, {"sim.t_end": 0.1}, controller=Recorder())
    seen.clear()
    true_q = []
    while not sim.finished:
        sim.tick()
        true_q.append(sim.q.copy())
    assert len(seen) == len(true_q) == 1001
    for k in range(80, 1001):
        assert np.allclose(seen[k][2], true_q[k - 80], rtol=0, atol=1e-12), k
    assert np.any(true_q[-1] != 0.0)


class Raises:
    def update(self, t, stamp, q, qd):
        if t >= 0.25:
            raise ValueError(f"my law gave up at t = {t}")
        return [0.0, 0.0]


def test_an_exception_ends_the_run_controller_failed_with_its_traceback(tmp_path):
    r = ppc.run(SCENARIO, SHORT, controller=Raises(), out=tmp_path / "r")
    assert r.status == "controller_failed"
    m = r.metrics["message"]
    assert "ValueError: my law gave up at t = 0.25" in m
    assert "Traceback (most recent call last)" in m and "in update" in m
    assert "test_controller.py" in m and "the law Raises failed at t = 0.25" in m
    assert abs(r.metrics["t_stop"] - 0.25) < 1e-12
    # the run is published whole, as any run that ended early
    written = ppc.run(SCENARIO, SHORT, controller=Raises())
    assert written.metrics == r.metrics
    assert (tmp_path / "r" / "metrics.json").is_file()
    for col in r.trajectory.values():
        assert np.all(np.isfinite(col))


@pytest.mark.parametrize(
    "value, what",
    [
        ([1.0, 2.0, 3.0], "expected shape (2,), one value per joint, got a sequence of 3"),
        (np.zeros(1), "expected shape (2,), one value per joint, got (1,)"),
        ("ab", "expected a 1-D float64 numpy array of 2 values"),
        (None, "expected a 1-D float64 numpy array of 2 values"),
        (["x", 1.0], "[0]: expected a number, got a str"),
    ],
)
def test_a_wrong_return_value_is_a_law_failure_naming_it(value, what):
    class Wrong:
        def update(self, t, stamp, q, qd):
            return value if t >= 0.1 else [0.0, 0.0]

    r = ppc.run(SCENARIO, SHORT, controller=Wrong())
    assert r.status == "controller_failed"
    m = r.metrics["message"]
    assert "the law failed with code -2" in m and what in m, m
    assert abs(r.metrics["t_stop"] - 0.1) < 1e-12


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_command_is_its_status_naming_the_joint(bad):
    class NonFinite:
        def update(self, t, stamp, q, qd):
            return np.array([0.0, bad if t >= 0.2 else 0.0])

    r = ppc.run(SCENARIO, SHORT, controller=NonFinite())
    assert r.status == "controller_failed"
    m = r.metrics["message"]
    assert "joint 2" in m and str(bad).lower() in m.lower(), m
    for col in r.trajectory.values():
        assert np.all(np.isfinite(col))


def test_a_failing_reset_is_reported_by_the_first_update():
    class BadReset:
        def reset(self):
            raise RuntimeError("no state to reset")

        def update(self, t, stamp, q, qd):
            return [0.0, 0.0]

    r = ppc.run(SCENARIO, SHORT, controller=BadReset())
    assert r.status == "controller_failed"
    assert "reset raised" in r.metrics["message"]
    assert "RuntimeError: no state to reset" in r.metrics["message"]


def test_objects_that_cannot_be_controllers_are_refused_before_anything_runs(tmp_path):
    with pytest.raises(TypeError, match="update"):
        ppc.run(SCENARIO, SHORT, controller=object(), out=tmp_path / "x")
    assert not (tmp_path / "x").exists()

    class BadReference:
        reference = "later"

        def update(self, t, stamp, q, qd):
            return [0.0, 0.0]

    with pytest.raises(ppc.ConfigError, match="reference"):
        ppc.run(SCENARIO, SHORT, controller=BadReference())
    with pytest.raises(TypeError, match="factory"):
        ppc.margin(SCENARIO, "delay.state.offset", controller=42)


class Interrupts:
    def __init__(self, at=0.3):
        self.at, self.calls = at, 0

    def update(self, t, stamp, q, qd):
        self.calls += 1
        if t >= self.at:
            raise KeyboardInterrupt
        return [0.0, 0.0]


def test_a_keyboard_interrupt_in_the_law_stops_the_run_as_ctrl_c(tmp_path):
    law = Interrupts()
    with pytest.raises(KeyboardInterrupt):
        ppc.run(SCENARIO, SHORT, controller=law, out=tmp_path / "out")
    # nothing published, the law not called after it
    assert not (tmp_path / "out").exists()
    assert law.calls == 3001
    # the simulator stops there too; run() again goes on from where it stopped
    sim = ppc.Simulator(SCENARIO, SHORT, controller=Interrupts())
    with pytest.raises(KeyboardInterrupt):
        sim.run()
    assert not sim.finished and sim.t < 1.0


def test_after_a_keyboard_interrupt_the_simulator_goes_on():
    class Once:
        fired = False

        def update(self, t, stamp, q, qd):
            if t >= 0.3 and not self.fired:
                self.fired = True
                raise KeyboardInterrupt
            return [0.0, 0.0]

    sim = ppc.Simulator(SCENARIO, SHORT, controller=Once())
    with pytest.raises(KeyboardInterrupt):
        sim.run()
    stopped = sim.t
    assert not sim.finished and 0.3 <= stopped < 1.0
    assert sim.run()["steps"] == 10_000 and sim.finished
    # tick by tick: the tick whose update raised raises, the next goes on
    sim = ppc.Simulator(SCENARIO, SHORT, controller=Once())
    with pytest.raises(KeyboardInterrupt):
        while sim.tick() is None:
            pass
    assert abs(sim.t - 0.3) < 1e-9
    assert sim.tick() is None and not sim.finished


def test_a_keyboard_interrupt_in_a_sweep_publishes_the_finished_runs_as_ctrl_c(tmp_path):
    f = tmp_path / "sweep.toml"
    f.write_text(SWEEP.format(base=SCENARIO.as_posix()))
    with pytest.raises(KeyboardInterrupt):
        ppc.sweep(f, out=tmp_path / "out", controller=Interrupts, jobs=1)
    marker = (tmp_path / "out" / ".ppc-output").read_text()
    assert "complete = false" in marker
    assert (tmp_path / "out" / "results.csv").read_text().count("\n") == 1  # the header only


def test_a_real_sigint_while_a_python_law_runs_interrupts_the_run(tmp_path):
    class SendsSigint:
        def update(self, t, stamp, q, qd):
            if abs(t - 0.2) < 1e-9:
                signal.raise_signal(signal.SIGINT)
            return [0.0, 0.0]

    with pytest.raises(KeyboardInterrupt):
        ppc.run(SCENARIO, {"sim.t_end": 20.0}, controller=SendsSigint(), out=tmp_path / "o")
    assert not (tmp_path / "o").exists()


SWEEP = """
name = "pd-kp"
base = "{base}"
mode = "grid"
set = ["sim.t_end=0.5", "controller.kind=pd_gravity"]

[[axis]]
key = "delay.state.offset"
values = [0.0, 0.004, 0.008]
"""


def test_a_sweep_with_a_factory_is_the_built_in_laws_sweep(tmp_path):
    f = tmp_path / "sweep.toml"
    f.write_text(SWEEP.format(base=SCENARIO.as_posix()))
    made = []

    def factory():
        law = PdGravity()
        made.append(law)
        return law

    mine = ppc.sweep(f, out=tmp_path / "mine", controller=factory, jobs=2)
    builtin = ppc.sweep(f, out=tmp_path / "builtin", jobs=2)
    assert mine.counts == builtin.counts and mine.counts["completed"] == 3
    a = (tmp_path / "mine" / "results.csv").read_text()
    b = (tmp_path / "builtin" / "results.csv").read_text()
    assert a == b
    # one object per run, and one per run to check it when the runs are built
    assert len(made) == 6
    # one range of a Dask task, with the factory
    plan = ppc._ppc.SweepPlan.load(str(f))
    rows, counts = plan.rows(0, 3, PdGravity)
    assert plan.header + rows == b and counts["completed"] == 3


def test_a_margin_search_with_a_factory_is_the_built_in_laws(tmp_path):
    common = dict(lo=0.0, hi=0.2, tol="0.01", jobs=2)
    over = "delay.state.offset"
    mine = ppc.margin(SCENARIO, over, {"sim.t_end": 1.0}, controller=PdGravity,
                      out=tmp_path / "m", **common)
    builtin = ppc.margin(SCENARIO, over, BUILTIN, **common)
    assert mine["margin"] == builtin["margin"] and mine["margin"] is not None
    assert [p["value"] for p in mine["points"]] == [p["value"] for p in builtin["points"]]
    assert [p["detail"]["status"] for p in mine["points"]] == [
        p["detail"]["status"] for p in builtin["points"]
    ]
    assert (tmp_path / "m" / "margin.json").is_file() and mine["out"] == tmp_path / "m"


def test_a_factory_that_raises_is_an_error_naming_it():
    def broken():
        raise RuntimeError("no gains given")

    with pytest.raises(ppc.MarginError, match="no gains given"):
        ppc.margin(SCENARIO, "delay.state.offset", SHORT, controller=broken)


def test_a_dask_sweep_with_a_factory_runs_the_python_laws_in_worker_processes(tmp_path):
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        from conftest import skipped

        skipped("dask.distributed is not installed (pip install 'dask[distributed]')")
    f = tmp_path / "sweep.toml"
    f.write_text(SWEEP.format(base=SCENARIO.as_posix()))
    builtin = ppc.sweep(f, out=tmp_path / "builtin", jobs=1)
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    try:
        r = ppc.sweep(f, client, tmp_path / "dask", controller=PdGravity, batch_size=1)
    finally:
        client.close()
        cluster.close()
    assert r.tasks == 3 and r.counts == builtin.counts
    assert r.results_csv.read_bytes() == builtin.results_csv.read_bytes()
