#!/usr/bin/env bash
# One sweep of the full report profile (the paper's bed and run lengths: 3e7 steps per point),
# run in chunks of at most CHUNK_S seconds (default 480, i.e. 8 minutes): each chunk is killed
# at its limit and the next continues from the sweep's checkpoints (every 1e5 steps) and
# finished points, appending to the same sweep folder, WORK/full/PART (WORK default out/report).
# ONE_CHUNK=1 runs a single chunk and exits 0 whether or not the sweep finished (for batch
# queues with short limits: resubmit until it prints "finished").
#
# Usage (from the repository root): scenarios/paper/full/run_part.sh gamma_n|k_n|A|vane
set -uo pipefail
part="${1:?usage: scenarios/paper/full/run_part.sh gamma_n|k_n|A|vane}"
chunk_s="${CHUNK_S:-480}"
work="${WORK:-out/report}"
bin=target/release/vibrodem
cargo build --release 2>&1 | tail -1
n=0
start=$(date +%s)
while :; do
  n=$((n + 1))
  timeout --signal=KILL "$chunk_s" "$bin" report --only "$part" --work "$work"
  rc=$?
  if [ "$rc" -eq 0 ]; then
    echo "$part: finished after $n chunk(s), $(( $(date +%s) - start )) s"
    exit 0
  fi
  if [ "$rc" -ne 137 ]; then
    echo "$part: failed with exit $rc (not a chunk limit)" >&2
    exit "$rc"
  fi
  echo "$part: chunk $n reached ${chunk_s} s; the next continues from the checkpoints"
  if [ "${ONE_CHUNK:-0}" = 1 ]; then
    exit 0
  fi
done
