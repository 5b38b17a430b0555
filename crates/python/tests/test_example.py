"""examples/python_plant.py: the loop closed around a plant written in Python (the paper's
arm in closed form, RK4, delays as ring buffers) agrees with `ppc run`."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

from conftest import PAPER, REPO, find_cli, read_csv, run_cli

#: What the example's run may differ by from `ppc run`, in rad and N m. The controller, the
#: observer and the delay reads are the same code on the same numbers; the plant evaluates the
#: closed form in the Rust order with the same libm, so here they agree bit for bit (the
#: printed difference is 0). A libm or float ordering that differs by an ulp per step stays
#: far below this (the closed loop is stable).
TOLERANCE = 1e-9


def example():
    path = REPO / "examples" / "python_plant.py"
    spec = importlib.util.spec_from_file_location("python_plant", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["python_plant"] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("scenario,t_end", [("delay1.toml", 1.0), ("delay3.toml", 0.5)])
def test_the_python_plant_agrees_with_ppc_run(scenario, t_end, tmp_path):
    overrides = {"sim.t_end": t_end}
    ours = example().simulate(PAPER / scenario, overrides)
    cli = find_cli()
    if cli is not None and cli.is_file():
        run_cli(cli, "run", str(PAPER / scenario), "--set", f"sim.t_end={t_end}", "--no-plots", "--out", str(tmp_path / "run"))
        ref = read_csv(tmp_path / "run" / "trajectory.csv")
    else:
        import ppc

        print("comparing with ppc.run (no CLI binary)")
        ref = ppc.run(PAPER / scenario, overrides).trajectory
    assert np.array_equal(ours["t"], ref["t"])
    worst = 0.0
    for c in ("q_1", "q_2", "qdot_1", "qdot_2", "q_ref_1", "q_ref_2", "u_1", "u_2", "f_1", "f_2", "d_hat_1", "d_hat_2"):
        worst = max(worst, float(np.max(np.abs(ours[c] - ref[c]))))
    print(f"{scenario}: largest difference from ppc run {worst:.3e}")
    assert worst <= TOLERANCE
    # and the run is the paper's: the arm tracks inside the funnel
    assert np.max(np.abs(ours["q_1"] - ours["q_ref_1"])) < 2.0
