#!/usr/bin/env bash
# One device call of a queue of jobs: the lines of a job file (blank lines and "#" comments
# skipped), each one command, run one after the other from $LIVE (outside the working tree) in a
# process session of its own, so the queue keeps the GPU busy from one call to the next while the
# machine stays warm. Each call starts the queue unless it is running (and otherwise hands it the
# job file as it now stands: the queue reads its next job from it after each one), waits up to
# WAIT seconds (or until it ends), then packs the folders that the jobs write (every path after an
# --out, relative to $LIVE) into $OUT/queue.tgz, and the log into $OUT/queue.log.
# A job that ended (well or not: see the log's "== rc" lines) is listed in $LIVE/done and not run
# again on that machine; a fresh machine starts every job again from the folders that travelled
# with the tree (sweeps and calibrations resume from their chunks), so unpack each call's archive
# into the tree before a call that may find the machine gone.
#
# Usage (on the device): bash benchmarks/device/queue.sh WAIT COMMIT JOBFILE
#   e.g. bash benchmarks/device/queue.sh 560 abc1234 benchmarks/device/results.jobs
# Here, after each call: cat <files_at>/queue.tgz* | tar xz   (in the repository's root; an
#   archive past 15 MiB comes back in parts, queue.tgz.part-00 and on)
WAIT=${1:-540}
export SWARMJAX_GIT_COMMIT=${2:-unknown}
JOBFILE=$(realpath "${3:?a job file}")
LIVE=${SWARMJAX_LIVE:-/tmp/live-queue}
# A later call on the same warm machine may run in another PID namespace, where kill -0 cannot
# see the queue; there a log written in the last 240 s counts as running. rc marks it ended.
log_fresh() { [ -f "$LIVE/queue.log" ] &&
              [ $(($(date +%s) - $(stat -c %Y "$LIVE/queue.log"))) -lt 240 ]; }
running() {
  [ ! -f "$LIVE/rc" ] && [ -f "$LIVE/pid" ] && { kill -0 "$(cat "$LIVE/pid")" 2>/dev/null || log_fresh; }
}
job_lines() { grep -v -e '^[[:space:]]*#' -e '^[[:space:]]*$' "$JOBFILE"; }
outs() { job_lines | grep -o -e '--out[ =][^ ]*' | cut -c7- | sort -u; }

mkdir -p "$LIVE" && cp "$JOBFILE" "$LIVE/jobs.new" && mv "$LIVE/jobs.new" "$LIVE/jobs"
if running; then
  echo "queue already running on this warm machine: $(wc -l <"$LIVE/done") of $(job_lines | wc -l) jobs done"
else
  if [ -z "$SWARMJAX_SKIP_SETUP" ]; then source benchmarks/device/setup.sh || exit 1; fi
  export PYTHONPATH=${PYTHONPATH:+$PYTHONPATH:}$PWD
  touch "$LIVE/done"
  before=$(wc -l <"$LIVE/done")  # counted now: the queue may finish a job before the line below
  for out in $(outs); do  # what travelled with the tree, unless this machine has it already
    [ -e "$LIVE/$out" ] || [ ! -e "$out" ] || { mkdir -p "$(dirname "$LIVE/$out")" &&
                                               cp -r "$out" "$LIVE/$out"; }
  done
  rm -f "$LIVE/rc"
  # shellcheck disable=SC2016  # expanded by the inner shell
  (cd "$LIVE" || exit 1; setsid bash -c 'failed=0
     next() { grep -v -e "^[[:space:]]*#" -e "^[[:space:]]*$" jobs | grep -vxF -f done | head -n 1; }
     while job=$(next) && [ -n "$job" ]; do
       echo "== $(date -u +%H:%M:%S) $job"
       eval "$job" </dev/null || { echo "== rc $?"; failed=$((failed + 1)); }
       echo "$job" >>done
     done >>queue.log 2>&1; echo "$failed" >rc' >/dev/null 2>&1 </dev/null & echo $! >"$LIVE/pid")
  touch "$LIVE/queue.log"  # fresh: the queue is running before it writes its first line
  echo "queue started: $(job_lines | wc -l) jobs, $before done before, commit $SWARMJAX_GIT_COMMIT"
fi

start=$(date +%s)
sleep 1  # let a short queue end before the first look
while running && [ $(($(date +%s) - start)) -lt "$WAIT" ]; do sleep 1; done
running && echo "still running after ${WAIT} s" || echo "queue ended ($(cat "$LIVE/rc" 2>/dev/null) jobs failed)"
written=$(cd "$LIVE" && outs | while read -r out; do [ -e "$out" ] && echo "$out"; done)
# shellcheck disable=SC2086  # written is a list of paths
[ -z "$written" ] || tar czf "$OUT/queue.tgz" --ignore-failed-read --warning=no-file-removed \
  --warning=no-file-changed --exclude='*.tmp' --exclude='*.tmp-*' --exclude=.lock -C "$LIVE" $written
# A file of $OUT may hold 16 MiB: a larger archive (a whole grid's) comes back in parts.
PART_MIB=${QUEUE_PART_MIB:-15}
if [ -f "$OUT/queue.tgz" ] && [ "$(stat -c %s "$OUT/queue.tgz")" -gt $((PART_MIB * 1024 * 1024)) ]; then
  split -b "${PART_MIB}M" -d "$OUT/queue.tgz" "$OUT/queue.tgz.part-" && rm "$OUT/queue.tgz"
fi
tr '\r' '\n' <"$LIVE/queue.log" | grep -v -i warp >"$OUT/queue.log"
grep '^== ' "$OUT/queue.log"
tail -n 15 "$OUT/queue.log"
