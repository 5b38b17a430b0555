"""Closing ppc's loop around a plant written in Python.

The controller and the disturbance observer are ppc's Rust components (``ppc.Controller``,
``ppc.Observer``, configured from a scenario exactly as ``ppc run`` configures them); the
plant (the paper's planar two-link arm in closed form, integrated by RK4), the disturbance
and the two delays (ring buffers read with linear interpolation) are plain Python/numpy
here: replace ``TwoLinkArm`` by your own robot or simulator.

One tick at ``t = k dt``, the order of ``ppc run`` (``crates/sim/src/lib.rs``):

1. the robot's state ``x(t)`` is pushed, stamped ``t``, into the measurement delay line;
2. at a control instant the controller gets ``x(t - tau_s)`` stamped ``t - tau_s`` and
   computes ``u``; ``u`` is pushed, stamped ``t``, into the command delay line;
3. the robot applies ``u(t - tau_u) - d_hat(t)``; the observer updates with ``x(t)`` and the
   torque applied since its previous update;
4. the plant advances over ``[t, t + dt]`` with ``F + d(t)`` held (RK4).

Run it (after ``pip install ./crates/python``)::

    python examples/python_plant.py                     # the paper's Delay 1, 2 s
    python examples/python_plant.py --t-end 10 --compare   # and compare with ppc.run

It agrees with ``ppc run`` on the paper's scenarios (``crates/python/tests/
test_example.py``, tolerance 1e-9): here bit for bit (Delay 1 over 10 s, Delay 3 with its
sine delays), because the controller, the observer and the delay reads are the same
arithmetic on the same inputs, and this plant evaluates the closed form in the order of
``crates/dynamics/src/two_link.rs`` with the same libm ``sin``/``cos``. A plant written in
another order (or numpy's vectorised ``sin``, which may differ from libm by an ulp) differs
by a few ulps per step; the closed loop is stable, so the difference stays near 1e-13.
"""

from __future__ import annotations

import argparse
import math
import time
from typing import Any, Dict, List, Mapping, Optional, Tuple

import numpy as np

import ppc

#: Reads within this of a stamp take that sample (``ppc_control``'s delay line tolerance).
TIME_TOLERANCE = 1e-9


class TwoLinkArm:
    """The paper's planar two-link arm (SPEC section 6), angles from the horizontal:

    ``M11 = I1 + I2 + L1^2 (m1/4 + m2) + m2 (L2^2/4 + L1 L2 cos q2)``,
    ``M12 = I2 + m2 (L2^2/4 + L1 L2 cos(q2) / 2)``, ``M22 = I2 + m2 L2^2/4``,
    ``h = m2 L1 L2 sin(q2) / 2``, ``C qd = (-h qd2 qd1 - h (qd1 + qd2) qd2, h qd1^2)``,
    ``G1 = (m1/2 + m2) g L1 cos q1 + G2``, ``G2 = m2 g L2 cos(q1 + q2) / 2``.
    """

    def __init__(self, robot: Mapping[str, Any]) -> None:
        if robot.get("kind", "two_link") != "two_link" or robot.get("inertia") != "standard":
            raise ValueError("this example's plant is the closed-form two_link arm, standard inertia")
        self.m1, self.m2 = robot["mass"]
        self.l1, self.l2 = robot["length"]
        self.i1, self.i2 = robot["link_inertia"]
        self.g = robot["g"]

    def acceleration(self, q: Tuple[float, float], v: Tuple[float, float], tau: Tuple[float, float]) -> Tuple[float, float]:
        """Forward dynamics ``qdd = M(q)^-1 (tau - C(q, qd) qd - G(q))``."""
        m1, m2, l1, l2, i1, i2, g = self.m1, self.m2, self.l1, self.l2, self.i1, self.i2, self.g
        s2, c2 = math.sin(q[1]), math.cos(q[1])
        cross = m2 * l1 * l2
        m22 = i2 + m2 * l2 * l2 / 4.0
        m12 = m22 + 0.5 * cross * c2
        m11 = i1 + m22 + l1 * l1 * (m1 / 4.0 + m2) + cross * c2
        h = 0.5 * m2 * l1 * l2 * s2
        g2 = 0.5 * m2 * g * l2 * math.cos(q[0] + q[1])
        g1 = (0.5 * m1 + m2) * g * l1 * math.cos(q[0]) + g2
        b1 = tau[0] - (-h * v[1] * v[0] - h * (v[0] + v[1]) * v[1] + g1)
        b2 = tau[1] - (h * v[0] * v[0] + g2)
        det = m11 * m22 - m12 * m12
        return ((m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det)

    def rk4(self, q: np.ndarray, v: np.ndarray, tau: Tuple[float, float], dt: float) -> None:
        """Advances ``(q, v)`` in place over ``dt`` with ``tau`` held (classical RK4)."""
        q0 = (float(q[0]), float(q[1]))
        v0 = (float(v[0]), float(v[1]))
        a1 = self.acceleration(q0, v0, tau)
        h = 0.5 * dt
        q2 = (q0[0] + h * v0[0], q0[1] + h * v0[1])
        v2 = (v0[0] + h * a1[0], v0[1] + h * a1[1])
        a2 = self.acceleration(q2, v2, tau)
        q3 = (q0[0] + h * v2[0], q0[1] + h * v2[1])
        v3 = (v0[0] + h * a2[0], v0[1] + h * a2[1])
        a3 = self.acceleration(q3, v3, tau)
        q4 = (q0[0] + dt * v3[0], q0[1] + dt * v3[1])
        v4 = (v0[0] + dt * a3[0], v0[1] + dt * a3[1])
        a4 = self.acceleration(q4, v4, tau)
        for i in range(2):
            q[i] = q0[i] + dt / 6.0 * (v0[i] + 2.0 * v2[i] + 2.0 * v3[i] + v4[i])
            v[i] = v0[i] + dt / 6.0 * (a1[i] + 2.0 * a2[i] + 2.0 * a3[i] + a4[i])


class DelayLine:
    """A ring buffer of stamped samples read at any time by linear interpolation.

    Before the first sample it gives the pre-history ``initial``; at or after the newest
    stamp (within ``TIME_TOLERANCE``) the newest sample; in between, the bracketing samples
    ``t0 <= t < t1`` interpolated. Queries that do not go backwards are O(1) (a cursor).
    """

    def __init__(self, width: int, capacity: int, initial: np.ndarray) -> None:
        self.times = np.zeros(capacity)
        self.values = np.zeros((capacity, width))
        self.initial = np.array(initial, dtype=np.float64)
        self.capacity = capacity
        self.pushed = 0
        self.cursor = 0  # sequence number of the last bracket's first sample

    def push(self, t: float, x: np.ndarray) -> None:
        slot = self.pushed % self.capacity
        self.times[slot] = t
        self.values[slot] = x
        self.pushed += 1

    def read(self, t: float) -> np.ndarray:
        if self.pushed == 0:
            return self.initial.copy()
        oldest = max(0, self.pushed - self.capacity)
        newest = self.pushed - 1
        time_of = lambda seq: self.times[seq % self.capacity]  # noqa: E731
        if t < time_of(oldest) - TIME_TOLERANCE:
            if self.pushed > self.capacity:
                raise ValueError(f"delay line: t = {t} is older than its history")
            return self.initial.copy()
        if t >= time_of(newest) - TIME_TOLERANCE:
            return self.values[newest % self.capacity].copy()
        j = max(self.cursor, oldest)
        if time_of(j) > t + TIME_TOLERANCE:
            j = oldest
        while time_of(j + 1) <= t + TIME_TOLERANCE:
            j += 1
        self.cursor = j
        t0 = time_of(j)
        x0 = self.values[j % self.capacity]
        if t <= t0 + TIME_TOLERANCE:
            return x0.copy()
        t1 = time_of(j + 1)
        x1 = self.values[(j + 1) % self.capacity]
        w = (t - t0) / (t1 - t0)
        return x0 + w * (x1 - x0)


def delay_of(spec: Mapping[str, Any]) -> Any:
    """``tau(t)`` of a resolved ``[delay.state]`` / ``[delay.input]`` table."""
    kind = spec.get("kind", "none")
    if kind == "none":
        return lambda t: 0.0
    if kind == "constant":
        value = float(spec["offset"])
        return lambda t: value
    if kind == "sine":
        o, a = float(spec["offset"]), float(spec["amplitude"])
        w, p = 2.0 * math.pi * float(spec["frequency_hz"]), float(spec["phase"])
        return lambda t: o + a * math.sin(w * t + p)
    raise ValueError(f"delay kind {kind!r}")


def simulate(scenario: ppc.Scenario = None, set: ppc.Overrides = None) -> Dict[str, np.ndarray]:
    """Runs the scenario with the Python plant; returns ``trajectory.csv``-like columns
    (``t``, ``q_i``, ``qdot_i``, ``q_ref_i``, ``u_i``, ``f_i``, ``d_hat_i``) at every ``record_every``-th
    tick and the last."""
    s = ppc.check(scenario, set)  # the resolved scenario: every default filled in
    sim = s["sim"]
    dt, t_end, every = float(sim["dt"]), float(sim["t_end"]), int(sim["record_every"])
    steps = int(round(t_end / dt))
    control_every = int(round(float(sim.get("control_period", dt)) / dt))
    noise = s.get("noise", {})
    if any(np.any(np.asarray(noise.get(k, 0.0)) != 0) for k in ("position_std", "velocity_std", "torque_std")):
        raise ValueError("this example adds no measurement or torque noise: set the noise to 0")
    if sim.get("sampled_observer", False) or sim.get("state_interpolation") != "linear" or sim.get("command_interpolation") != "linear":
        raise ValueError("this example reads the delays linearly and runs the observer every step")

    arm = TwoLinkArm(s["robot"])
    controller = ppc.Controller(scenario, set)  # the components `ppc run` configures
    observer = ppc.Observer(scenario, set)
    dist = s["disturbance"]
    d_a, d_f, d_p, d_o = ([float(x) for x in dist[k]] for k in ("amplitude", "frequency_hz", "phase", "offset"))
    d_w = [2.0 * math.pi * f for f in d_f]
    tau_s = delay_of(s["delay"]["state"])
    tau_u = delay_of(s["delay"]["input"])

    n = 2
    q = np.array(s["initial"]["q"], dtype=float)
    v = np.array(s["initial"]["qd"], dtype=float)
    bound = float(s["delay"]["input"].get("bound", 0.0))
    span = 0.05 + max(abs(float(s["delay"]["state"].get("offset", 0.0))) + abs(float(s["delay"]["state"].get("amplitude", 0.0))), bound)
    capacity = int(span / dt) + 8
    measurements = DelayLine(2 * n, capacity, np.concatenate([q, v]))
    commands = DelayLine(n, capacity, np.zeros(n))
    f_prev = np.zeros(n)
    rows: List[List[float]] = []

    # t = k / (1/dt) when 1/dt is whole (as the simulator: t prints as 1.9663, not 1.96630...2)
    rate = round(1.0 / dt)
    whole = abs(rate * dt - 1.0) < 1e-12
    for k in range(steps + 1):
        t = k / rate if whole else k * dt
        # 1. the state, stamped at the robot
        measurements.push(t, np.concatenate([q, v]))
        # 2. the controller side, at control instants
        if k % control_every == 0:
            stamp = t - tau_s(t)
            y = measurements.read(stamp)
            status = controller.update(t, stamp, y[:n], y[n:])
            if not status.ok:
                print(f"t = {t}: controller status {status}")
                break
        u = controller.command
        commands.push(t, u)
        # 3. the robot side: the delayed command, the observer, the applied torque
        u_applied = commands.read(t - tau_u(t))
        ostatus = observer.update(t, q, v, f_prev)
        if not ostatus.ok:
            print(f"t = {t}: observer status {ostatus}")
            break
        d_hat = observer.estimate
        f = u_applied - d_hat
        f_prev = f
        d = [d_o[i] + d_a[i] * math.sin(d_w[i] * t + d_p[i]) for i in range(n)]
        if k % every == 0 or k == steps:
            rows.append([t, *q, *v, *controller.reference(t), *u, *f, *d_hat])
        if k == steps:
            break
        # 4. the plant over [t, t + dt], F + d held
        arm.rk4(q, v, (float(f[0] + d[0]), float(f[1] + d[1])), dt)

    data = np.array(rows)
    names = ["t"] + [f"{c}_{i}" for c in ("q", "qdot", "q_ref", "u", "f", "d_hat") for i in (1, 2)]
    return {name: data[:, j].copy() for j, name in enumerate(names)}


def main(argv: Optional[List[str]] = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenario", nargs="?", help="a scenario file (default: the paper's Delay 1)")
    parser.add_argument("--t-end", type=float, default=2.0, help="horizon [s] (default 2)")
    parser.add_argument("--compare", action="store_true", help="also run ppc.run and compare")
    args = parser.parse_args(argv)
    overrides = {"sim.t_end": args.t_end}
    started = time.perf_counter()
    ours = simulate(args.scenario, overrides)
    took = time.perf_counter() - started
    rmse = [float(np.sqrt(np.mean((ours[f"q_{i}"] - ours[f"q_ref_{i}"]) ** 2))) for i in (1, 2)]
    print(
        f"Python plant: {len(ours['t'])} rows to t = {ours['t'][-1]} s in {took:.2f} s; "
        f"RMSE of the recorded rows, joints 1, 2: {rmse[0]:.6f}, {rmse[1]:.6f} rad"
    )
    if args.compare:
        ref = ppc.run(args.scenario, overrides).trajectory
        for c in ("q_1", "q_2", "u_1", "u_2"):
            print(f"  max |{c} - ppc.run| = {np.max(np.abs(ours[c] - ref[c])):.3e}")


if __name__ == "__main__":
    main()
