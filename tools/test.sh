#!/usr/bin/env bash
# The whole test suite, the README's test command: the Rust tests (`cargo test --workspace`,
# which also compiles and runs the C and C++ examples against the C ABI and, where Slurm is
# installed, a sharded sweep on a single-node cluster), then the Python package's tests
# (tools/python-tests.sh: a venv under target/python-venv with maturin, numpy, pytest, dask).
# A test that cannot run here says SKIPPED in the log; .ci/run installs what makes it run.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "== cargo test --workspace"
cargo test --workspace
echo "== the Python tests"
tools/python-tests.sh
