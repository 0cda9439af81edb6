#!/bin/bash
#SBATCH --job-name=safegpt-sweep
#SBATCH --array=1-16
#SBATCH --cpus-per-task=8
#SBATCH --time=02:00:00
#SBATCH --output=logs/sweep-%a.out
#SBATCH --open-mode=append

# One slice per array task, on all the task's cores. Arguments after the script name go to
# `safegpt sweep` (`--set ...`, `--policies ...`). From the environment: SAFEGPT (the binary),
# SCENARIO, OUT, and SHARDS (the slice count; set it when resubmitting a single task).
# --resume: a requeued or resubmitted task keeps every run it finished and runs only the
# rest; the first attempt starts from an empty folder.
set -euo pipefail
shards="${SHARDS:-${SLURM_ARRAY_TASK_COUNT}}"
echo "task ${SLURM_ARRAY_TASK_ID}/${shards} (job ${SLURM_JOB_ID}, restart ${SLURM_RESTART_COUNT:-0})"
"${SAFEGPT:-safegpt}" sweep "${SCENARIO:-scenarios/fleet_sweep.scn}" "$@" \
    --shard "${SLURM_ARRAY_TASK_ID}/${shards}" \
    --jobs "${SLURM_CPUS_PER_TASK}" --quiet --resume \
    --out "${OUT:-results/fleet_sweep}/shard-${SLURM_ARRAY_TASK_ID}"
