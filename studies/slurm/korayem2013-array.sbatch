#!/bin/bash
# flexsa on a Slurm cluster, step 1 of 2: one shard of the study per array task.
#
#   job=$(sbatch --parsable --array=0-15 studies/slurm/korayem2013-array.sbatch)
#   sbatch --dependency=afterok:$job studies/slurm/merge.sbatch
#
# Task I of an array of N tasks evaluates shard I/N (flexsa run --shard slurm) into its own
# store, FLEXSA_DIR/<study name>.shard-I-of-N.flexsa.sqlite; it writes no report. A task that
# failed or was killed resumes its store when resubmitted (README, "Running on a cluster"):
#
#   sbatch --array=3,7 --export=ALL,FLEXSA_SHARDS=16 studies/slurm/korayem2013-array.sbatch
#
# Settings, from the environment of sbatch (which passes it to the job); defaults in brackets:
#   FLEXSA        the flexsa binary                           [flexsa on PATH]
#   FLEXSA_STUDY  the study file                              [studies/korayem2013.json]
#   FLEXSA_DIR    directory of the shard stores, one per study run, on a file system every
#                 node can write with working locks; each task writes only its own store
#                                                             [flexsa-<study file name>]
#   FLEXSA_SHARDS only to rerun tasks of an array of this many: the shard is then
#                 SLURM_ARRAY_TASK_ID/FLEXSA_SHARDS (a rerun array has other bounds)  [unset]
# Relative paths are taken from the directory sbatch was called in.
# --cpus-per-task is the number of worker threads (--threads SLURM_CPUS_PER_TASK): change
# both at once by changing it here or on the sbatch command line.
#SBATCH --job-name=flexsa-shard
#SBATCH --cpus-per-task=4
#SBATCH --time=02:00:00
#SBATCH --output=flexsa-shard-%A_%a.out
set -euo pipefail

FLEXSA=${FLEXSA:-flexsa}
FLEXSA_STUDY=${FLEXSA_STUDY:-studies/korayem2013.json}
FLEXSA_DIR=${FLEXSA_DIR:-flexsa-$(basename "$FLEXSA_STUDY" .json)}
study=$(realpath "$FLEXSA_STUDY")
mkdir -p "$FLEXSA_DIR"
cd "$FLEXSA_DIR"
if [ -n "${FLEXSA_SHARDS:-}" ]; then
    shard="$SLURM_ARRAY_TASK_ID/$FLEXSA_SHARDS"
else
    shard=slurm
fi
exec "$FLEXSA" run "$study" --shard "$shard" --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet
