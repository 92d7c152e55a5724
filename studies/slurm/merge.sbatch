#!/bin/bash
# flexsa on a Slurm cluster, step 2 of 2: merge the shard stores and write the report.
#
#   job=$(sbatch --parsable --array=0-15 studies/slurm/korayem2013-array.sbatch)
#   sbatch --dependency=afterok:$job studies/slurm/merge.sbatch
#
# afterok: it starts only once every task of the array has succeeded (a failed task keeps it
# pending: rerun that task, then submit this again with afterok on the rerun). It merges
# FLEXSA_DIR/*.shard-*-of-*.flexsa.sqlite into FLEXSA_MERGED (replacing an earlier merge,
# which the shards reproduce), then analyses it: `flexsa run --store` computes nothing on a
# complete store and writes the report, identical (apart from run and provenance) to a
# single-machine run.
#
# Settings, from the environment of sbatch; defaults in brackets (the first three as in
# korayem2013-array.sbatch):
#   FLEXSA         the flexsa binary                          [flexsa on PATH]
#   FLEXSA_STUDY   the study file                             [studies/korayem2013.json]
#   FLEXSA_DIR     directory of the shard stores              [flexsa-<study file name>]
#   FLEXSA_MERGED  the merged store                           [FLEXSA_DIR/merged.flexsa.sqlite]
#   FLEXSA_REPORT  the report                                 [<study file name>.report.json]
# Relative paths are taken from the directory sbatch was called in.
#SBATCH --job-name=flexsa-merge
#SBATCH --cpus-per-task=4
#SBATCH --time=00:30:00
#SBATCH --output=flexsa-merge-%j.out
set -euo pipefail

FLEXSA=${FLEXSA:-flexsa}
FLEXSA_STUDY=${FLEXSA_STUDY:-studies/korayem2013.json}
name=$(basename "$FLEXSA_STUDY" .json)
FLEXSA_DIR=${FLEXSA_DIR:-flexsa-$name}
FLEXSA_MERGED=${FLEXSA_MERGED:-$FLEXSA_DIR/merged.flexsa.sqlite}
FLEXSA_REPORT=${FLEXSA_REPORT:-$name.report.json}

shopt -s nullglob
shards=("$FLEXSA_DIR"/*.shard-*-of-*.flexsa.sqlite)
if [ ${#shards[@]} -eq 0 ]; then
    echo "merge.sbatch: no shard stores in $FLEXSA_DIR" >&2
    exit 2
fi
rm -f "$FLEXSA_MERGED" "$FLEXSA_MERGED-wal" "$FLEXSA_MERGED-shm"
"$FLEXSA" merge -o "$FLEXSA_MERGED" "${shards[@]}"
"$FLEXSA" status "$FLEXSA_MERGED"
"$FLEXSA" run "$FLEXSA_STUDY" --store "$FLEXSA_MERGED" -o "$FLEXSA_REPORT" \
    --threads "${SLURM_CPUS_PER_TASK:-1}" --quiet
