#!/usr/bin/env bash
# The Python package's tests: creates (or reuses) a venv under target/python-venv, installs
# maturin, numpy, pytest, dask[distributed], pandas (and mypy for the stub check) from PyPI,
# builds the wheel of crates/python and installs it, builds the CLI (the tests compare with
# `ppc run` and `ppc sweep`), and runs pytest on crates/python/tests. Prints what it skips.
#
#   tools/python-tests.sh                 # dev profile: reuses `cargo test`'s build (~1 min)
#   PPC_PYTHON_PROFILE=release tools/python-tests.sh    # optimised wheel (benchmarks)
#   tools/python-tests.sh -k sweep        # extra arguments go to pytest
#
# Environment: PYTHON (the interpreter for the venv, default python3), PPC_PYTHON_VENV (the
# venv, default target/python-venv), PPC_PYTHON_PROFILE (a cargo profile, default dev; the
# CLI is built on it too), PPC_PYTHON_PREPARE_ONLY=1 (only create the venv and install the
# packages, then stop: .ci/run does it in the background while cargo compiles).
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
venv="${PPC_PYTHON_VENV:-$root/target/python-venv}"
profile="${PPC_PYTHON_PROFILE:-dev}"
python="${PYTHON:-python3}"

if ! command -v "$python" >/dev/null 2>&1; then
    echo "SKIPPED: the Python tests: no $python on PATH (set PYTHON=...)" >&2
    exit 0
fi
if [ ! -x "$venv/bin/python" ]; then
    echo "python-tests: creating the venv $venv"
    "$python" -m venv "$venv"
fi
py="$venv/bin/python"
pip=("$py" -m pip install --quiet --disable-pip-version-check)
"${pip[@]}" 'maturin>=1.9.4,<2' 'numpy>=1.21' pytest 'dask[distributed]' pandas
if ! "${pip[@]}" mypy 2>/dev/null; then
    if [ "${PPC_REQUIRE_MYPY:-}" = 1 ]; then
        echo "python-tests: PPC_REQUIRE_MYPY=1 but mypy did not install" >&2
        exit 1
    fi
    echo "python-tests: SKIPPED installing mypy (the stub check will be skipped)" >&2
fi

if [ -n "${PPC_PYTHON_PREPARE_ONLY:-}" ]; then
    # .ci/run prepares the venv in the background while cargo compiles.
    echo "python-tests: venv $venv ready"
    exit 0
fi

echo "python-tests: building the wheel (cargo profile $profile)"
wheels="$root/target/python-wheels"
rm -rf "$wheels"
started=$(date +%s)
"$venv/bin/maturin" build --quiet -m crates/python/Cargo.toml --profile "$profile" \
    --interpreter "$py" --out "$wheels"
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps \
    "$wheels"/ppc-*.whl
echo "python-tests: wheel built and installed in $(($(date +%s) - started)) s"

echo "python-tests: building the CLI (cargo build -p ppc-cli --profile $profile)"
cargo build --quiet -p ppc-cli --profile "$profile"
case "$profile" in
  dev|test) bindir=debug ;;
  bench) bindir=release ;;
  *) bindir="$profile" ;;
esac
export PPC_BIN="$root/target/$bindir/ppc"
export PPC_REPO="$root"

cd "$root/crates/python"
status=0
"$py" -m pytest -q -rs -p no:cacheprovider tests "$@" || status=$?
# pytest's 5 means no test was collected: a failure here (the suite must run).
exit "$status"
