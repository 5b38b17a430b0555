#!/usr/bin/env bash
# Same-machine Pinocchio C++ timings (see tools/pinocchio_bench.cpp). From the repository root:
#   pip install pin && apt-get install -y libeigen3-dev && bash tools/pinocchio_bench.sh
# (PYTHON=/path/to/venv/bin/python selects the interpreter that has `pin`; default python3.)
# Compiles the algorithms from Pinocchio's headers at -O3 (no -march=native), like our
# release build; takes about 4 minutes on 2 cores.
set -euo pipefail
PY=${PYTHON:-python3}
cd "$(dirname "$0")/.."
# PINOCCHIO_BENCH_DIR=dir keeps the compiled binary there and reuses it on the next run.
work=${PINOCCHIO_BENCH_DIR:-$(mktemp -d)}
mkdir -p "$work"
prefix=$("$PY" -c "import pathlib, pinocchio; print(next(p for p in pathlib.Path(pinocchio.__file__).parents if p.name == 'cmeel.prefix'))")
for r in two_link ur5 panda; do
  "$PY" -c "import pinocchio as pin; pin.buildModelFromUrdf('robots/$r.urdf').saveToBinary('$work/$r.bin')"
done
[ -x "$work/bench" ] || g++ -O3 -DNDEBUG -std=c++17 -Wno-deprecated-declarations \
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 \
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12 \
  -I"$prefix/include" -I/usr/include/eigen3 tools/pinocchio_bench.cpp -o "$work/bench" \
  -L"$prefix/lib" -lpinocchio_default -lboost_serialization -Wl,-rpath,"$prefix/lib"
"$PY" -c "import pinocchio as pin; print('Pinocchio', pin.__version__)"
"$work/bench" "$work/two_link.bin" "$work/ur5.bin" "$work/panda.bin"
[ -n "${PINOCCHIO_BENCH_DIR:-}" ] || rm -rf "$work"
