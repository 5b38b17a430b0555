#!/usr/bin/env bash
# The whole test suite, the README's test command: the Rust tests (`cargo test --workspace`,
# which also compiles and runs the C and C++ examples against the C ABI and, where Slurm is
# installed, a sharded sweep on a single-node cluster), then the Python package's tests
# (tools/python-tests.sh: a venv under target/python-venv with maturin, numpy, pytest, dask).
# A test that cannot run here says SKIPPED in the log; .ci/run installs what makes it run.
#
#   tools/test.sh                         # cargo's test profile (dev: quick to build)
#   PPC_TEST_PROFILE=release tools/test.sh    # everything on the release profile (what CI
#                                         # does: the README's `cargo run --release` and the
#                                         # reproduction then reuse the same build)
set -euo pipefail
cd "$(dirname "$0")/.."
profile="${PPC_TEST_PROFILE:-}"
case "$profile" in
  "") args=() ;;
  release) args=(--release) ;;
  *) args=(--profile "$profile") ;;
esac
echo "== cargo test --workspace ${args[*]:-}"
cargo test --workspace "${args[@]}"
echo "== the Python tests"
PPC_PYTHON_PROFILE="${PPC_PYTHON_PROFILE:-${profile:-dev}}" tools/python-tests.sh
