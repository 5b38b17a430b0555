"""Shared fixtures: the repository, the ``ppc`` CLI (for the comparisons with ``ppc run`` and
``ppc sweep``), short scenarios, and a visible SKIPPED line where something is missing."""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Dict, List, Optional

import numpy as np
import pytest

REPO = Path(os.environ.get("PPC_REPO", Path(__file__).resolve().parents[3]))
PAPER = REPO / "scenarios" / "paper"
#: The paper's scenario, shortened (the transient and the first cycles of the reference).
SHORT = {"sim.t_end": 0.5}


def skipped(reason: str) -> None:
    """Skips the test with a line on the real stderr (visible whatever pytest captures)."""
    sys.__stderr__.write(f"SKIPPED: {reason}\n")
    pytest.skip(reason)


def find_cli() -> Optional[Path]:
    """The ``ppc`` binary: ``$PPC_BIN``, else ``target/{debug,release}/ppc``, else PATH."""
    env = os.environ.get("PPC_BIN")
    if env:
        return Path(env)
    for profile in ("debug", "release"):
        p = REPO / "target" / profile / "ppc"
        if p.is_file():
            return p
    found = shutil.which("ppc")
    return Path(found) if found else None


@pytest.fixture(scope="session")
def cli() -> Path:
    p = find_cli()
    if p is None or not p.is_file():
        skipped("no ppc CLI binary (cargo build -p ppc-cli, or set PPC_BIN)")
    assert p is not None
    return p


def run_cli(cli: Path, *args: str, cwd: Optional[Path] = None) -> subprocess.CompletedProcess:
    """Runs the CLI, asserting it exits 0."""
    r = subprocess.run([str(cli), *args], capture_output=True, text=True, cwd=cwd, timeout=600)
    assert r.returncode == 0, f"ppc {' '.join(args)}: exit {r.returncode}\n{r.stderr}"
    return r


def read_csv(path: Path) -> Dict[str, np.ndarray]:
    """A numeric CSV as float columns."""
    with open(path, newline="") as f:
        rows: List[List[str]] = list(csv.reader(f))
    header, body = rows[0], rows[1:]
    return {h: np.array([float(r[j]) for r in body]) for j, h in enumerate(header)}


@pytest.fixture(scope="session")
def paper_delay1() -> Path:
    return PAPER / "delay1.toml"
