#!/usr/bin/env bash
# The README's table of `ppc init` scenarios: for every robot the tests have, the scenario
# `ppc init` writes (full 10 s horizon, Delay 1), its first run, and its delay margins by
# `ppc margin` (the input delay with its bound tied to it, tau_u = taubar_u; the state delay),
# printed as a Markdown table. Usage: tools/init-margins.sh [OUT_DIR]; PPC_EXAMPLE_ROBOT_DATA
# adds the Talos arm, the Z1 and the Kinova arm (as in .ci/run). Needs a release build.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p ppc-cli
ppc="$PWD/target/release/ppc"
out="${1:-runs/init-margins}"
mkdir -p "$out"
real=crates/dynamics/tests/fixtures/real
robots=("two_link" "two_link_urdf" "planar3" "ur5" "panda" "$real/ur5_robot.urdf" "$real/ur10_robot.urdf"
        "$real/xarm7.urdf" "$real/so100.urdf" "$real/panda.urdf --tip panda_hand")
if [ -n "${PPC_EXAMPLE_ROBOT_DATA:-}" ]; then
  for f in talos_left_arm.urdf z1.urdf kinova.urdf; do
    p=$(find "$PPC_EXAMPLE_ROBOT_DATA" -name "$f" | head -n 1)
    [ -n "$p" ] && robots+=("$p")
  done
fi
echo "| robot | joints | first run (10 s) | RMSE [rad], max over joints | max \|e\|/λ | input delay margin (τ̄_u tied) | state delay margin |"
echo "|---|---|---|---|---|---|---|"
for r in "${robots[@]}"; do
  set -- $r
  name=$(basename "$1" .urdf)
  file="$out/$name.toml"
  $ppc init "$@" --out "$file" --force > "$out/$name.init.txt" 2>&1
  status=$(grep -E '^derived' "$out/$name.init.txt" | sed 's/^derived *//; s/;.*//')
  m=$(python3 - "$out/$name.init.txt" <<'PY'
import re, sys
t = [l for l in open(sys.argv[1]) if l.startswith("derived")][0]
rmse = [float(x) for x in re.search(r"RMSE \[([^\]]*)\]", t).group(1).split(",")]
ratio = float(re.search(r"max \|e\|/lambda ([0-9.]+)", t).group(1))
print(f"{max(rmse):.4f}|{ratio:.3f}|{len(rmse)}")
PY
)
  IFS='|' read -r rmse ratio dof <<< "$m"
  margin() {
    $ppc margin "$file" --over "$1" --lo 0 --out "$out/$name-$2" --force > /dev/null 2>&1
    python3 - "$out/$name-$2/margin.json" <<'PY'
import json, sys
m = json.load(open(sys.argv[1]))
f = lambda x: "-" if x is None else f"{1e3 * x:.3g} ms"
mono = "" if m["monotone"] else ", not monotone"
print(f'{f(m["margin"])} (first failing {f(m["first_failing"])}{mono})')
PY
  }
  input=$(margin delay.input.offset,delay.input.bound input)
  state=$(margin delay.state.offset state)
  echo "| \`ppc init ${r#$real/}\` | $dof | $status | $rmse | $ratio | $input | $state |"
done
