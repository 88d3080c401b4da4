#!/bin/bash
# A convergence-region sweep on 8 nodes: 16 MPI tasks a node, 4 threads a task. Submit with
# `sbatch scripts/slurm/basin.sbatch`; submit it again after a time-out to continue (docs/hpc.md).
#SBATCH --job-name=mskstab-basin
#SBATCH --nodes=8
#SBATCH --ntasks-per-node=16
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --signal=TERM@120   # SIGTERM to the tasks 2 minutes before the limit: the checkpoint is written
#SBATCH --requeue           # preemption or node failure queues the job again (a time-out does not)
set -euo pipefail
# Since Slurm 22.05 srun does not inherit --cpus-per-task: without this each task's threads share a core.
export SRUN_CPUS_PER_TASK="$SLURM_CPUS_PER_TASK"
# results/ must be on a file system that every node sees: the checkpoint is written beside --out.
srun mskstab basin --config study.toml --threads "$SLURM_CPUS_PER_TASK" \
     --resume --checkpoint-every 300 --out results/basin
