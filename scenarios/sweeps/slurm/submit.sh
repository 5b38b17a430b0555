#!/bin/bash
# Queues a sweep on Slurm as N shards (a job array of shard.sbatch) and its merge
# (merge.sbatch), which runs once every shard succeeded (and is cancelled if one fails).
#
#   scenarios/sweeps/slurm/submit.sh SWEEP.toml N [SHARDS_DIR [OUT_DIR]]
#
# e.g. `PPC=$PWD/target/release/ppc scenarios/sweeps/slurm/submit.sh scenarios/sweeps/k11.toml 4`
# gives merged/results.csv, the same bytes as `ppc sweep scenarios/sweeps/k11.toml`'s.
# Environment: PPC, the ppc binary (default: ppc on PATH); WAIT=1 to return only when the
# merge has finished, with its exit code (sbatch --wait).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
usage="usage: submit.sh SWEEP.toml N [SHARDS_DIR [OUT_DIR]]"
sweep=${1:?$usage}
n=${2:?$usage}
shards=${3:-shards}
out=${4:-merged}
if ! [[ "$n" =~ ^[1-9][0-9]*$ ]]; then
    echo "submit.sh: N = '$n' is not a whole number >= 1; $usage" >&2
    exit 2
fi
array=$(sbatch --parsable --array="0-$((n - 1))" "$here/shard.sbatch" "$sweep" "$shards")
array=${array%%;*} # --parsable prints "id" or "id;cluster"
echo "shards: job array $array, tasks 0-$((n - 1)) -> $shards/I"
merge_args=(--parsable "--dependency=afterok:$array" --kill-on-invalid-dep=yes)
if [[ "${WAIT:-0}" == 1 ]]; then
    merge_args+=(--wait)
fi
merge=$(sbatch "${merge_args[@]}" "$here/merge.sbatch" "$shards" "$out")
echo "merge: job ${merge%%;*} after $array -> $out"
