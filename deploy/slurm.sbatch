#!/bin/bash
# Renders an animation as a Slurm array job: array task I renders shard I/8, the frames f with
# f mod 8 = I, so the 8 tasks together write exactly the frames of one unsharded run.
# Submit from the repository root:   sbatch deploy/slurm.sbatch
# Another scene:                     SCENE=shots/s01.toml sbatch deploy/slurm.sbatch
# The shard count (8) must equal the number of array tasks (--array=0-7).
#SBATCH --job-name=gridrt-frames
#SBATCH --array=0-7
#SBATCH --gpus=1
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=logs/gridrt-%A_%a.out

set -euo pipefail
SCENE="${SCENE:-assets/scenes/example.toml}"
mkdir -p logs frames stats
# One stats file per task (JSON Lines, one object per frame); a failed frame ends the task
# with a non-zero exit that names the frame, and `sbatch --array=I` reruns just that task.
gridrt render $SCENE --size 1280x720 --out frames/f_####.png --shard ${SLURM_ARRAY_TASK_ID}/8 --stats stats/shard_${SLURM_ARRAY_TASK_ID}.jsonl --quiet
