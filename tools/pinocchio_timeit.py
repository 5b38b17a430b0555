#!/usr/bin/env python3
"""Times Pinocchio's algorithms through its Python bindings (pip package `pin`).

Each figure is the best of 7 timeit repeats of 200,000 calls. The Python call itself (argument
conversion, result array) costs a few hundred ns: the script also prints an "empty call"
baseline, `pin.isNormalized(model, q)` (converts a model and a vector, does almost no work),
and the figures with it subtracted. The conversion of more arguments and of the returned
array is not in that baseline, so the subtracted figures still overstate the C++ cost; see
tools/pinocchio_bench.sh for the C++ figures.  Run:  python3 tools/pinocchio_timeit.py
"""

import pathlib
import timeit

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    print("Pinocchio", pin.__version__)
    for name in ["two_link", "ur5", "panda"]:
        m = pin.buildModelFromUrdf(str(ROOT / "robots" / f"{name}.urdf"))
        d = m.createData()
        rng = np.random.default_rng(0)
        q = pin.randomConfiguration(m, -np.ones(m.nq), np.ones(m.nq))
        v, a = rng.uniform(-1, 1, m.nv), rng.uniform(-1, 1, m.nv)
        env = dict(pin=pin, m=m, d=d, q=q, v=v, a=a)

        def t(stmt, n=200_000):
            return min(timeit.repeat(stmt, globals=env, number=n, repeat=7)) / n * 1e9

        base = t("pin.isNormalized(m, q)")
        calls = {
            "rnea": "pin.rnea(m, d, q, v, a)",
            "crba": "pin.crba(m, d, q)",
            "aba": "pin.aba(m, d, q, v, a)",
            "coriolis": "pin.computeCoriolisMatrix(m, d, q, v)",
            "nle": "pin.nonLinearEffects(m, d, q, v)",
            "gravity": "pin.computeGeneralizedGravity(m, d, q)",
        }
        raw = {k: t(s) for k, s in calls.items()}
        print(f"{name}: baseline {base:.0f} ns; raw / minus baseline:",
              ", ".join(f"{k} {x:.0f}/{x - base:.0f}" for k, x in raw.items()))


if __name__ == "__main__":
    main()
