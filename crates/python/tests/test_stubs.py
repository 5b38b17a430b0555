"""The wheel ships its type stubs, and they match the native module (mypy's stubtest)."""

from __future__ import annotations

import inspect
import os
import subprocess
import sys
from pathlib import Path

import pytest

import ppc
from conftest import skipped


def test_the_package_ships_its_stubs():
    root = Path(ppc.__file__).parent
    assert (root / "py.typed").is_file() and (root / "_ppc.pyi").is_file()
    native = Path(ppc._ppc.__file__)
    assert native.name.startswith("_ppc.") and native.suffix == ".so"
    assert "abi3" in native.name


def test_every_public_item_has_a_docstring():
    for name in ppc.__all__:
        item = getattr(ppc, name)
        if inspect.isclass(item) or inspect.isroutine(item):
            assert (item.__doc__ or "").strip(), name
    for cls in (ppc.Simulator, ppc.Controller, ppc.Observer, ppc.Model, ppc.Status):
        for attr, value in vars(cls).items():
            if not attr.startswith("_"):
                assert (getattr(value, "__doc__", "") or "").strip(), f"{cls.__name__}.{attr}"


def test_the_stubs_match_the_native_module(tmp_path):
    try:
        import mypy  # noqa: F401
    except ImportError:
        if os.environ.get("PPC_REQUIRE_MYPY") == "1":
            pytest.fail("PPC_REQUIRE_MYPY=1 but mypy is not installed: the stub check cannot run")
        skipped("mypy is not installed: the stub check (mypy.stubtest) did not run")
    r = subprocess.run(
        # (PEP 800's @disjoint_base markers are not written: every class here is @final)
        [sys.executable, "-m", "mypy.stubtest", "ppc._ppc", "--ignore-disjoint-bases"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    # the package type-checks strictly against its stubs (as a user's code sees it)
    r = subprocess.run(
        [sys.executable, "-m", "mypy", "--strict", "-p", "ppc"],
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout + r.stderr
