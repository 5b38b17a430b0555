#!/bin/bash
# One shard of a ppc sweep per task of a Slurm job array: task I of N runs the runs
# I, I+N, I+2N, ... of the sweep (ppc sweep --shard I/N) into SHARDS_DIR/I. Queue it with
# submit.sh beside this file, which also queues the merge; or by hand:
#
#   sbatch --array=0-3 scenarios/sweeps/slurm/shard.sbatch scenarios/sweeps/k11.toml shards
#   sbatch --dependency=afterok:<array job id> scenarios/sweeps/slurm/merge.sbatch shards merged
#
# The array must be 0-based and dense (--array=0-(N-1)): the task id is the shard index and
# the task count the shard count. PPC names the ppc binary (default: ppc on PATH); Slurm passes
# the submitting shell's environment on to the tasks.
#SBATCH --job-name=ppc-shard
#SBATCH --array=0-3
#SBATCH --cpus-per-task=2
#SBATCH --output=ppc-shard-%A_%a.out
set -euo pipefail
sweep=${1:?usage: sbatch --array=0-N-1 shard.sbatch SWEEP.toml [SHARDS_DIR]}
shards=${2:-shards}
exec "${PPC:-ppc}" sweep "$sweep" \
    --shard "$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT" \
    --out "$shards/$SLURM_ARRAY_TASK_ID" \
    --jobs "${SLURM_CPUS_PER_TASK:-0}"
