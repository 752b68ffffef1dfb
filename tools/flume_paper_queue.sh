#!/bin/bash
# flume_paper_queue.sh DEADLINE MODEL ANGLE [ANGLE ...]: the paper-resolution flume runs one after the
# other (issue 5, dx 5 mm, to t = 3 s) until DEADLINE, a future time date(1) reads (11:45 is today's;
# 2026-12-22T03:00Z); a deadline already past is refused.
#
# Each angle's run goes on in chunks of tools/flume_paper_chunk.sh until its chunks.log says it reached
# t = 3; then the next angle starts, in the same job. Every chunk is given -wall_time_limit up to
# DEADLINE, so the last one ends cleanly with its checkpoint before it. No chunk starts with less than
# MIN_CHUNK_S seconds left (default 900: the 744k-particle set-up and the first, slow steps take minutes
# and the first checkpoint comes after 0.02 s of flow). A chunk that exits non-zero stops the queue: its
# run.log says why, and a rerun of this script would only repeat it.
#
# The environment of tools/flume_paper_chunk.sh (RUNS, BIN, RANKS) passes through; CHUNK replaces the
# chunk script (default: tools/flume_paper_chunk.sh beside this one).
#
#   RUNS=/work/runs BIN=/work/runs/granular_isph_<commit> nohup setsid bash tools/flume_paper_queue.sh \
#       11:45 mu_i 45 65 > /dev/null 2>&1 < /dev/null &
set -u
[ $# -ge 3 ] || { echo "usage: $0 DEADLINE MODEL ANGLE [ANGLE ...]" >&2; exit 2; }
deadline=$(date -d "$1" +%s) || { echo "$0: DEADLINE '$1' is not a time date(1) reads" >&2; exit 2; }
# date(1) reads a bare 01:30 as today's: given late in the evening for the night, that is in the past
if [ "$deadline" -le "$(date +%s)" ]; then
  echo "$0: DEADLINE '$1' is $(date -u -d "@$deadline" +%FT%TZ), already past; give a date with the time" \
    "(e.g. $(date -u -d tomorrow +%F)T01:30Z)" >&2
  exit 2
fi
model=$2
shift 2
ROOT=$(cd "$(dirname "$0")/.." && pwd)
RUNS=${RUNS:-$ROOT/output}
CHUNK=${CHUNK:-$ROOT/tools/flume_paper_chunk.sh}
MIN_CHUNK_S=${MIN_CHUNK_S:-900}
export RUNS

# 0 when the run's last chunk ended well at t = 3 s (the flow time of chunks.log's last line)
reached_end() {
  tail -n 1 "$1/chunks.log" 2>/dev/null |
    awk '/^chunk end/ && $4 == "rc" && $5 == 0 { found = ($NF + 0 >= 3 - 1e-6) } END { exit !found }'
}

for angle in "$@"; do
  run=$RUNS/3d_paper_${model}_${angle}
  while ! reached_end "$run"; do
    left=$((deadline - $(date +%s)))
    if [ "$left" -lt "$MIN_CHUNK_S" ]; then
      echo "queue: ${left} s to the deadline, under MIN_CHUNK_S = $MIN_CHUNK_S; $run goes on next time"
      exit 0
    fi
    bash "$CHUNK" "$angle" "$model" "$left"
    rc=$?
    if [ "$rc" -ne 0 ]; then
      echo "queue: the chunk of $run exited with $rc (see $run/run.log); the queue stops" >&2
      exit "$rc"
    fi
  done
  echo "queue: $run reached t = 3 s"
done
