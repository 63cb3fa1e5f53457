#!/bin/bash
# A pellicle sweep as a Slurm job array: every task runs its share of the sweep's
# points (the share comes from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT),
# skipping the points already done, and writes the summary of all points done
# so far. Submit with as many tasks as you like (at most the number of points):
#
#   sbatch --array=0-3 scripts/slurm/sweep.sbatch SWEEP.toml
#
# Set PELLICLE to the binary if it is not on PATH (sbatch --export=ALL,PELLICLE=...).
# Resubmit the same command after a time limit or a failure: only what is missing
# runs. `pellicle sweep SWEEP.toml --status` lists it, `--merge` writes the summary.
#
# --signal=B:TERM@60 sends SIGTERM to this script's process, which `exec` makes
# pellicle itself, a minute before the time limit.
#SBATCH --job-name=pellicle-sweep
#SBATCH --time=01:00:00
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --signal=B:TERM@60
#SBATCH --output=slurm-%A_%a.out
set -euo pipefail
if [ $# -lt 1 ]; then
    echo "usage: sbatch --array=0-N scripts/slurm/sweep.sbatch SWEEP.toml [pellicle sweep options]" >&2
    exit 1
fi
exec "${PELLICLE:-pellicle}" sweep "$@"
