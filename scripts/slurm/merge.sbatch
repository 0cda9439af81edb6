#!/bin/bash
#SBATCH --job-name=safegpt-merge
#SBATCH --cpus-per-task=1
#SBATCH --time=00:30:00
#SBATCH --output=logs/merge.out

# Submit with --dependency=afterok:<array job id>: it starts once every slice has finished.
set -euo pipefail
out="${OUT:-results/fleet_sweep}"
"${SAFEGPT:-safegpt}" merge "${out}"/shard-* --out "${out}/all"
"${SAFEGPT:-safegpt}" report "${out}/all" > "${out}/tables.md"
