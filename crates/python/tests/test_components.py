"""ppc.Controller, ppc.Observer, ppc.Status: against `ppc run`'s trajectory, the SPEC's golden
values, every status path, and the numpy argument checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ppc
from conftest import PAPER, find_cli, read_csv, run_cli

#: Delay 1, shortened, every tick recorded (so that the measurement the controller saw, x at
#: t - 8 ms, is a recorded row: the delay is 80 plant steps).
EVERY_TICK = {"sim.t_end": 0.5, "sim.record_every": 1}
LAG = 80


def trajectory(tmp_path, overrides):
    """`ppc run`'s trajectory.csv (the CLI's, when it is built; else ppc.run's, the same code)."""
    cli = find_cli()
    if cli is None or not cli.is_file():
        print("comparing with ppc.run (no CLI binary)")
        return ppc.run(PAPER / "delay1.toml", overrides).trajectory
    args = [a for k, v in overrides.items() for a in ("--set", f"{k}={v}")]
    run_cli(cli, "run", str(PAPER / "delay1.toml"), *args, "--no-plots", "--out", str(tmp_path / "run"))
    return read_csv(tmp_path / "run" / "trajectory.csv")


def test_controller_reproduces_the_u_column_of_ppc_run(tmp_path):
    tr = trajectory(tmp_path, EVERY_TICK)
    c = ppc.Controller(PAPER / "delay1.toml", EVERY_TICK)
    assert c.active and c.dof == 2 and c.max_state_delay == 0.008 and c.min_period == 1e-4
    t, q, qd = tr["t"], np.stack([tr["q_1"], tr["q_2"]], 1), np.stack([tr["qdot_1"], tr["qdot_2"]], 1)
    q0 = np.zeros(2)  # the pre-history: x = x(0) for t < 0
    u = np.zeros((len(t), 2))
    for k in range(len(t)):
        j = k - LAG
        status = c.update(t[k], t[k] - 0.008, q[j] if j >= 0 else q0, qd[j] if j >= 0 else q0)
        assert status.ok and status.code == ppc.Code.OK, (k, status)
        if k % 2:
            c.command_into(u[k])  # in place, into a row of u
        else:
            u[k] = c.command
    # The simulator reads x(t - 8 ms) from its history at a stamp within the delay line's
    # 1 ns of a sample, so it took that sample itself: the same inputs, bit for bit the
    # same command.
    assert np.array_equal(u, np.stack([tr["u_1"], tr["u_2"]], 1))
    # the reference the law used is x_d at the stamp
    assert c.reference_time(0.3, 0.292) == 0.292
    assert np.allclose(c.reference(0.292), [math.pi / 12 * math.sin(0.2 * math.pi * 0.292), math.pi / 12 * math.cos(0.2 * math.pi * 0.292)], atol=1e-15)
    d = c.diagnostics
    assert set(d) == {"z", "sigma", "mu", "integral", "position_bound", "velocity_bound", "velocity_error"}
    assert np.allclose(d["velocity_error"], d["sigma"] * d["velocity_bound"], atol=1e-12)


PAPER_PPC = dict(
    k_position=[2.0, 0.25],
    k_velocity=[25.0, 10.0],
    position_funnel=(2.0, 0.05, 3.0),
    velocity_funnel=(4.0, 2.0, 2.0),
    input_delay_bound=0.015,
    reference={"amplitude": [math.pi / 12] * 2, "frequency_hz": [0.1, 0.1], "phase": [0.0, math.pi / 2]},
    max_state_delay=0.008,
    min_period=1e-4,
)


def test_plain_parameters_give_the_spec_golden_command_and_the_scenario_controller():
    c = ppc.Controller.ppc(**PAPER_PPC)
    s = ppc.Controller(PAPER / "delay1.toml")
    z = np.zeros(2)
    for ctl in (c, s):
        assert ctl.update(0.0, -0.008, z, z).ok
    # SPEC golden value u(0) of the paper's Delay-1 controller
    assert np.allclose(c.command, [-0.015812660, 0.158209399], atol=1e-8)
    rng = np.random.default_rng(7)
    for k in range(1, 200):
        q, qd = rng.normal(0, 0.05, 2), rng.normal(0, 0.1, 2)
        t = k * 1e-4
        assert c.update(t, t - 0.008, q, qd) == s.update(t, t - 0.008, q, qd)
        assert np.array_equal(c.command, s.command)


def test_bad_plain_parameters_list_every_problem():
    bad = dict(PAPER_PPC, k_position=[2.0, -0.25], position_funnel=(2.0, 0.0, 3.0), min_period=0.0)
    with pytest.raises(ppc.ConfigError) as e:
        ppc.Controller.ppc(**bad)
    paths = {(p.path, p.joint) for p in e.value.problems}
    assert ("k_position", 1) in paths and ("min_period", None) in paths
    assert any(p.path == "position_funnel.end" for p in e.value.problems)
    assert all(p.message and p.fix for p in e.value.problems)
    with pytest.raises(ValueError, match="3 funnels for 2 joints"):
        ppc.Controller.ppc(**dict(PAPER_PPC, velocity_funnel=[(4.0, 2.0, 2.0)] * 3))
    with pytest.raises(ValueError, match="unknown key `amp`"):
        ppc.Controller.ppc(**dict(PAPER_PPC, reference={"amp": [1, 1]}))


def test_every_status_path_of_the_controller():
    c = ppc.Controller(PAPER / "delay1.toml", activate=False)
    z = np.zeros(2)
    s = c.update(0.0, -0.008, z, z)
    assert (s.name, s.code, s.ok) == ("NOT_ACTIVE", ppc.Code.NOT_ACTIVE, False)
    c.activate()
    assert c.update(0.0, -0.008, z, z).ok and c.last_update == (0.0, -0.008)
    held = c.command
    s = c.update(0.0, -0.008, z, z)
    assert s.name == "TIME_NOT_INCREASING" and s.value == 0.0
    s = c.update(0.03, 0.01, z, z)
    assert s.name == "STAMP_TOO_OLD" and s.value == pytest.approx(0.02)
    s = c.update(0.002, 0.003, z, z)
    assert s.name == "STAMP_IN_FUTURE" and s.value == pytest.approx(0.001)
    s = c.update(0.003, -0.009, z, z)
    assert s.name == "STAMP_BACKWARDS" and s.value == pytest.approx(-0.001)
    s = c.update(0.004, 0.004 - 0.008, np.array([0.0, math.nan]), z)
    assert (s.name, s.joint, math.isnan(s.value)) == ("NON_FINITE_MEASUREMENT", 1, True)
    s = c.update(math.inf, 0.0, z, z)
    assert s.name == "NON_FINITE_TIME"
    assert np.array_equal(c.command, held)  # a failed update holds the command
    # e = 3 rad against lambda_11(stamp) ~ 2: z = e / lambda >= 1 at joint 1, position stage
    s = c.update(0.005, 0.005 - 0.008, np.array([3.0, 0.0]), z)
    assert (s.name, s.joint, s.stage, s.ok) == ("FUNNEL_LEFT", 0, "position", False)
    assert s.value >= 1.0 and np.array_equal(c.command, held)
    assert repr(s).startswith("Status(name='FUNNEL_LEFT', code=2, joint=0, stage='position'")
    c.deactivate()
    assert not c.active and c.update(0.006, -0.002, z, z).name == "NOT_ACTIVE"
    c.reset()
    assert not c.active and c.last_update is None and np.array_equal(c.command, z)


def test_status_codes_are_the_rust_ones():
    for code in ppc.Code:
        assert ppc._ppc.code_name(int(code)) == code.name
    assert ppc._ppc.code_name(len(ppc.Code)) == "UNKNOWN"


def test_numpy_arguments_are_checked_and_converted():
    c = ppc.Controller(PAPER / "delay1.toml")
    ref = ppc.Controller(PAPER / "delay1.toml")
    z = np.zeros(2)
    assert ref.update(0.0, -0.008, z, z).ok
    # integers, float32, lists and strided views are converted, with the same command
    assert c.update(0.0, -0.008, np.zeros(2, dtype=np.int64), [0, 0]).ok
    assert np.array_equal(c.command, ref.command)
    c2 = ppc.Controller(PAPER / "delay1.toml")
    assert c2.update(0.0, -0.008, np.zeros(4)[::2], np.zeros(2, dtype=np.float32)).ok
    assert np.array_equal(c2.command, ref.command)
    t = 1e-4
    with pytest.raises(TypeError, match=r"q: expected a float64 array .* dtype bool \(booleans\); convert it"):
        c.update(t, t - 0.008, np.zeros(2, dtype=bool), z)
    with pytest.raises(TypeError, match="complex"):
        c.update(t, t - 0.008, z, np.zeros(2, dtype=complex))
    with pytest.raises(TypeError, match="strings"):
        c.update(t, t - 0.008, np.array(["a", "b"]), z)
    with pytest.raises(ValueError, match=r"q: expected shape \(2,\), one value per joint, got \(3,\)"):
        c.update(t, t - 0.008, np.zeros(3), z)
    with pytest.raises(ValueError, match=r"got \(2, 1\)"):
        c.update(t, t - 0.008, np.zeros((2, 1)), z)
    with pytest.raises(ValueError, match="a sequence of 3"):
        c.update(t, t - 0.008, [0.0, 0.0, 0.0], z)
    with pytest.raises(TypeError, match=r"qd\[1\]: expected a number, got a str"):
        c.update(t, t - 0.008, z, [0.0, "x"])
    with pytest.raises(TypeError, match="got a float"):
        c.update(t, t - 0.008, 0.0, z)
    # none of these reached the component: the next update is the first after t = 0
    assert c.update(t, t - 0.008, z, z).ok


def test_command_into_and_estimate_into_write_in_place_or_refuse():
    c = ppc.Controller(PAPER / "delay1.toml")
    o = ppc.Observer(PAPER / "delay1.toml")
    rng = np.random.default_rng(11)
    out = np.full(2, np.nan)
    strided = np.full(6, np.nan)
    est = np.full(2, np.nan)
    for k in range(20):
        t, q, qd = k * 1e-4, rng.normal(0, 0.05, 2), rng.normal(0, 0.1, 2)
        assert c.update(t, t - 0.008, q, qd).ok
        assert c.command_into(out) is None
        c.command_into(strided[::3])
        assert np.array_equal(out, c.command) and np.array_equal(strided[::3], c.command)
        assert o.update(t, q, qd, out).ok
        o.estimate_into(est)
        assert np.array_equal(est, o.estimate)
    assert np.isnan(strided[1:3]).all()  # only the view's elements were written
    frozen = np.zeros(2)
    frozen.setflags(write=False)
    with pytest.raises(ValueError, match="read-only"):
        c.command_into(frozen)
    with pytest.raises(ValueError, match=r"out: expected shape \(2,\), one value per joint, got \(3,\)"):
        c.command_into(np.zeros(3))
    with pytest.raises(TypeError, match="float64 numpy array of 2 values"):
        c.command_into(np.zeros(2, dtype=np.float32))
    with pytest.raises(TypeError, match="got a list"):
        o.estimate_into([0.0, 0.0])
    assert np.array_equal(frozen, [0.0, 0.0])


def test_observer_reproduces_the_d_hat_column_of_ppc_run(tmp_path):
    tr = trajectory(tmp_path, EVERY_TICK)
    o = ppc.Observer(PAPER / "delay1.toml", EVERY_TICK)
    assert o.active and o.is_observer and o.period == 1e-4 and o.dof == 2
    q = np.stack([tr["q_1"], tr["q_2"]], 1)
    qd = np.stack([tr["qdot_1"], tr["qdot_2"]], 1)
    f = np.stack([tr["f_1"], tr["f_2"]], 1)
    d_hat = np.zeros_like(q)
    f_prev = np.zeros(2)
    for k, t in enumerate(tr["t"]):
        assert o.update(t, q[k], qd[k], f_prev).ok
        d_hat[k] = o.estimate
        f_prev = f[k]
    # the same arithmetic on the same numbers: bit for bit
    assert np.array_equal(d_hat, np.stack([tr["d_hat_1"], tr["d_hat_2"]], 1))
    assert o.last_time == tr["t"][-1]


def test_actuate_is_the_robot_side_of_ppc_run_in_one_call(tmp_path):
    # With a torque limit that acts: the observer updated with the torque applied since the
    # previous update, then F = u_applied - d_hat, saturated: the simulator's f column.
    limited = dict(EVERY_TICK, **{"robot.torque_limit": [40.0, 1.0]})
    tr = trajectory(tmp_path, limited)
    o = ppc.Observer(PAPER / "delay1.toml", limited)
    q = np.stack([tr["q_1"], tr["q_2"]], 1)
    qd = np.stack([tr["qdot_1"], tr["qdot_2"]], 1)
    u = np.stack([tr["u_1"], tr["u_2"]], 1)
    f = np.stack([tr["f_1"], tr["f_2"]], 1)
    assert np.any(np.abs(f[:, 1]) == 1.0), "the limit never acted"
    applied = np.zeros_like(f)
    out = np.zeros(2)
    for k, t in enumerate(tr["t"]):
        u_applied = u[k - LAG] if k >= LAG else np.zeros(2)
        assert o.actuate(t, q[k], qd[k], u_applied).ok
        o.applied_into(out)
        applied[k] = out
    assert np.array_equal(applied, f)
    assert np.array_equal(o.applied, f[-1])
    # the safe state: F = -damping qd, saturated
    t = tr["t"][-1] + 1e-4
    assert o.actuate_safe(t, q[-1], qd[-1], 2.0).ok
    assert list(o.applied) == [float(np.clip(-2.0 * v, -lim, lim)) for v, lim in zip(qd[-1], (40.0, 1.0))]
    with pytest.raises(ValueError, match="damping"):
        o.actuate_safe(t, q[-1], qd[-1], -1.0)
    with pytest.raises(ValueError):
        o.actuate(t, q[-1], qd[-1], [1.0])


def test_observer_from_a_model_and_its_statuses():
    model = ppc.Model("two_link")
    a = ppc.Observer.super_twisting(model, 1e-4)
    b = ppc.Observer(PAPER / "delay1.toml")
    rng = np.random.default_rng(3)
    for k in range(50):
        q, qd, f = rng.normal(0, 0.1, 2), rng.normal(0, 0.5, 2), rng.normal(0, 1.0, 2)
        assert a.update(k * 1e-4, q, qd, f) == b.update(k * 1e-4, q, qd, f)
        assert np.array_equal(a.estimate, b.estimate)
    est = a.estimate
    s = a.update(60e-4, np.zeros(2), np.zeros(2), np.zeros(2))  # skipped samples
    assert s.name == "PERIOD_MISMATCH" and s.value == pytest.approx(11e-4)
    s = a.update(50e-4, np.zeros(2), np.zeros(2), np.array([math.inf, 0.0]))
    assert (s.name, s.joint) == ("NON_FINITE_TORQUE", 0)
    assert np.array_equal(a.estimate, est)  # unchanged by failed updates
    chen = ppc.Observer.chen(model, 1e-4, c=2.4, y="lower_triangular")
    assert chen.update(0.0, np.zeros(2), np.zeros(2), np.zeros(2)).ok
    with pytest.raises(ValueError, match="lower_triangular"):
        ppc.Observer.chen(model, 1e-4, y="diagonal")
    with pytest.raises(ppc.ConfigError) as e:
        ppc.Observer.super_twisting(model, -1.0, alpha1=0.0)
    assert {p.path for p in e.value.problems} == {"observer.period", "observer.alpha1"}
    none = ppc.Observer(set={"observer.kind": "none"})
    assert not none.is_observer and none.update(0.0, np.ones(2), np.ones(2), np.ones(2)).ok
    assert np.array_equal(none.estimate, np.zeros(2))
    a.deactivate()
    assert a.update(51e-4, np.zeros(2), np.zeros(2), np.zeros(2)).name == "NOT_ACTIVE"
    a.reset()
    assert not a.active and a.last_time is None and np.array_equal(a.estimate, np.zeros(2))


def test_plain_parameters_default_to_the_scenario_files_reference():
    # Without `reference` keys, Controller.ppc takes a scenario file's defaults (the paper's
    # reference, phases 0 and pi/2): the same controller as the scenario with the same gains.
    bare = dict(PAPER_PPC, reference={})
    c = ppc.Controller.ppc(**bare)
    s = ppc.Controller(PAPER / "delay1.toml")
    assert np.array_equal(c.reference(0.7), s.reference(0.7))
    assert np.allclose(c.reference(0.0), [0.0, math.pi / 12], atol=1e-15)
    # Three joints: the defaults are the paper's two-joint values, an error naming the key.
    three = dict(PAPER_PPC, k_position=[1.0] * 3, k_velocity=[1.0] * 3, reference={})
    with pytest.raises(ValueError, match=r'reference\["amplitude"\] is not given.*3 joints'):
        ppc.Controller.ppc(**three)


def test_type_errors_name_the_argument():
    with pytest.raises(TypeError, match="k_position: expected one gain per joint"):
        ppc.Controller.ppc(**dict(PAPER_PPC, k_position=2.0))
    with pytest.raises(TypeError, match="velocity_funnel"):
        ppc.Controller.ppc(**dict(PAPER_PPC, velocity_funnel="wide"))
    with pytest.raises(TypeError, match="reference"):
        ppc.Controller.ppc(**dict(PAPER_PPC, reference=[1, 2]))


def test_status_messages_say_what_to_do():
    c = ppc.Controller(PAPER / "delay1.toml")
    z = np.zeros(2)
    assert c.update(0.0, -0.008, z, z).ok
    # 0.01 ms older than the constant delay: refused, and the message names the key to raise.
    s = c.update(0.01, 0.01 - 0.00801, z, z)
    assert s.name == "STAMP_TOO_OLD"
    assert "delay.state.tolerance" in s.message and str(s) == s.message
    # With the tolerance, the same measurement is accepted.
    t = ppc.Controller(PAPER / "delay1.toml", {"delay.state.tolerance": 0.002})
    assert t.max_state_delay == pytest.approx(0.010)
    assert t.update(0.0, -0.008, z, z).ok and t.update(0.01, 0.01 - 0.00801, z, z).ok
    # Updates faster than min_period (2 ms here) overrun the output history: HISTORY, whose
    # message says so and names the fix.
    h = ppc.Controller(PAPER / "delay1.toml", {"sim.control_period": 0.002})
    statuses = [h.update(k * 1e-4, k * 1e-4 - 0.008, z, z) for k in range(400)]
    history = [s for s in statuses if s.name == "HISTORY"]
    assert history, [s.name for s in statuses][:20]
    assert "faster than min_period" in history[0].message and "sim.control_period" in history[0].message
