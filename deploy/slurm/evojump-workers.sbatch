#!/usr/bin/env bash
# An array of `evojump worker` tasks on a Slurm cluster, all leasing trials from one
# PostgreSQL. Each array task is one process with one worker per CPU it was given.
#
#   export EVOJUMP_DATABASE='postgres://evojump:PASSWORD@db.example.org:5432/evojump?sslmode=require'
#   sbatch --array=0-15 deploy/slurm/evojump-workers.sbatch      # 16 tasks
#
# Stopping at the time limit: `--signal=B:TERM@120` makes Slurm send SIGTERM to this batch
# script 120 s before the job's end. The script forwards it to the worker, which stops
# claiming, finishes the generation in flight, releases its lease and exits 0, so the
# trial is resumed at once by any other worker (not after the lease runs out). Raise the
# 120 s if one generation of your jobs takes longer. A task killed anyway (node failure,
# scancel -s KILL) loses only its generations in flight: its lease expires and another
# worker resumes the trial from its checkpoint, bit-identically.
#
# A worker whose database stays unreachable past --store-deadline exits non-zero; with
# --requeue, Slurm runs the task again later.
#
#SBATCH --job-name=evojump-workers
#SBATCH --array=0-3
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=4
#SBATCH --mem-per-cpu=256M
#SBATCH --time=04:00:00
#SBATCH --signal=B:TERM@120
#SBATCH --requeue
#SBATCH --output=evojump-worker-%A_%a.log
set -euo pipefail

: "${EVOJUMP_DATABASE:?set EVOJUMP_DATABASE to the shared postgres:// URL}"
case "$EVOJUMP_DATABASE" in
  postgres://* | postgresql://*) ;;
  *) echo "EVOJUMP_DATABASE must be a postgres:// URL: SQLite cannot be shared across nodes" >&2; exit 2 ;;
esac
EVOJUMP=${EVOJUMP:-evojump}
cpus=${SLURM_CPUS_PER_TASK:-1}

# One worker per CPU, each evaluating on its own thread (helpers fill idle threads).
"$EVOJUMP" worker \
  --database "$EVOJUMP_DATABASE" \
  --workers "$cpus" \
  --threads "$cpus" \
  --store-deadline "${EVOJUMP_STORE_DEADLINE:-120s}" &
worker=$!

# Forward Slurm's early SIGTERM (and scancel's) to the worker, then wait for it to finish
# its generation in flight and release its leases.
stop() {
  echo "$(date -Is) SIGTERM: stopping the worker (task ${SLURM_ARRAY_TASK_ID:-0})"
  kill -TERM "$worker" 2>/dev/null || true
}
trap stop TERM INT

# `wait` returns early when a trapped signal arrives: wait again until the worker is gone.
status=0
while kill -0 "$worker" 2>/dev/null; do
  wait "$worker" && status=0 || status=$?
done
echo "$(date -Is) worker exited with status $status"
exit "$status"
