#!/bin/bash
# Merges the shards of a ppc sweep (shard.sbatch) into OUT_DIR: results.csv and sweep.toml
# byte-identical to `ppc sweep SWEEP.toml`'s. Queue it after the shard array succeeded:
#
#   sbatch --dependency=afterok:<array job id> scenarios/sweeps/slurm/merge.sbatch shards merged
#
# `ppc sweep merge` refuses (exit 2, naming the directory) a missing, duplicated, incomplete
# or foreign shard: clean SHARDS_DIR before queueing another split of the sweep.
#SBATCH --job-name=ppc-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=ppc-merge-%j.out
set -euo pipefail
shards=${1:-shards}
out=${2:-merged}
exec "${PPC:-ppc}" sweep merge "$shards"/* --out "$out"
