#!/usr/bin/env python3
"""Reference fixtures for ppc-dynamics, computed with Pinocchio.

For every robots/*.urdf and crates/dynamics/tests/fixtures/*.urdf, writes
crates/dynamics/tests/fixtures/<stem>.json with, for STATES seeded random states:

    q, qd      joint positions and velocities (one angle per continuous joint)
    qdd        accelerations, and tau = rnea(q, qd, qdd)
    tau_in     torques, and qdd_aba = aba(q, qd, tau_in)
    M          crba(q), symmetrised (Pinocchio fills the upper triangle)
    nle        nonLinearEffects(q, qd)             = C qd + G
    g          computeGeneralizedGravity(q)        = G
    C          computeCoriolisMatrix(q, qd)        (row-major n x n lists)

Matrices are lists of rows; every float is written with Python's repr, which round-trips.
The model is built with pinocchio.buildModelFromUrdf (fixed base) and Pinocchio's default
gravity (0, 0, -9.81), the same as ppc-dynamics's default; the two planar arms are rotated
into a vertical plane in their URDF files, so no gravity change is needed for them.
Continuous joints have nq = 2 in Pinocchio: q = (cos t, sin t) is passed for angle t.

Regenerate (from the repository root; needs `pip install pin`, PyPI package "pin"):

    python3 tools/make_robots.py          # only if the robot tables changed
    python3 tools/pinocchio_fixtures.py

The committed fixtures were made with Pinocchio 4.1.0 (pip package pin 4.1.0, numpy 2.4),
Python 3.11. The Rust tests (crates/dynamics/tests/pinocchio.rs) compare to them at
|a - b| <= 1e-9 max(1, |b|) and need no Python.
"""

import json
import pathlib
import sys

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "crates" / "dynamics" / "tests" / "fixtures"
STATES = 24
SEED = 20261214


def to_pin_q(model, angles):
    """Our q (one coordinate per joint) -> Pinocchio's configuration vector."""
    q = np.zeros(model.nq)
    for k, jm in enumerate(model.joints[1:]):
        iq, nq = jm.idx_q, jm.nq
        if nq == 1:
            q[iq] = angles[k]
        elif nq == 2:  # continuous (unbounded revolute): (cos, sin)
            q[iq], q[iq + 1] = np.cos(angles[k]), np.sin(angles[k])
        else:
            raise SystemExit(f"joint {model.names[k + 1]} has nq = {nq}: not a 1-DOF joint")
    return q


def rows(m):
    return [[float(x) for x in r] for r in np.asarray(m)]


def vec(v):
    return [float(x) for x in np.asarray(v).ravel()]


def fixture(path):
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    n = model.nv
    if model.njoints - 1 != n:
        raise SystemExit(f"{path}: expected only 1-DOF joints")
    rng = np.random.default_rng(SEED)
    lower = np.full(n, -np.pi)
    upper = np.full(n, np.pi)
    for k, jm in enumerate(model.joints[1:]):
        if jm.shortname().startswith("JointModelP"):  # prismatic: stay within +-0.5 m
            lower[k], upper[k] = -0.5, 0.5
    states = []
    for _ in range(STATES):
        ang = rng.uniform(lower, upper)
        qd = rng.uniform(-2.0, 2.0, n)
        qdd = rng.uniform(-5.0, 5.0, n)
        tau_in = rng.uniform(-20.0, 20.0, n)
        q = to_pin_q(model, ang)
        tau = pin.rnea(model, data, q, qd, qdd).copy()
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T
        nle = pin.nonLinearEffects(model, data, q, qd).copy()
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        C = pin.computeCoriolisMatrix(model, data, q, qd).copy()
        a = pin.aba(model, data, q, qd, tau_in).copy()
        states.append({
            "q": vec(ang), "qd": vec(qd), "qdd": vec(qdd), "tau": vec(tau),
            "tau_in": vec(tau_in), "qdd_aba": vec(a),
            "M": rows(M), "nle": vec(nle), "g": vec(g), "C": rows(C),
        })
    doc = {
        "robot": path.stem,
        "urdf": str(path.relative_to(ROOT)),
        "generator": "tools/pinocchio_fixtures.py",
        "pinocchio_version": pin.__version__,
        "gravity": vec(model.gravity.linear),
        "joint_names": list(model.names[1:]),
        "states": states,
    }
    out = OUT / f"{path.stem}.json"
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {out.relative_to(ROOT)}: {n} DOF, {STATES} states, Pinocchio {pin.__version__}")


def main():
    paths = sorted((ROOT / "robots").glob("*.urdf")) + sorted(OUT.glob("*.urdf"))
    if not paths:
        sys.exit("no URDF files found")
    for p in paths:
        fixture(p)


if __name__ == "__main__":
    main()
