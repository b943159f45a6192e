#!/usr/bin/env bash
# One device call of the full-grid sweep.
#
# The sweep runs in a process session of its own (setsid) in $LIVE, outside the working tree that
# every call replaces, so it keeps the GPU busy between calls for as long as the machine stays
# warm. Each call starts it unless it is running, waits up to WAIT seconds (or until it ends),
# then packs the folder's tables and chunks as they stand into $OUT/sweep.tgz (the summary, report
# and figures are rebuilt here by `swarmjax report`); an archive past 15 MiB, as a whole grid's
# is, comes back in parts (sweep.tgz.part-00, -01, ...: a file of $OUT may hold 16 MiB). A fresh
# machine starts from the results/sweep that travelled with the tree. Every file of a sweep is written whole (renamed) and
# a resumed sweep drops stale chunks, so any snapshot resumes correctly.
#
# Usage (on the device): bash benchmarks/device/sweep.sh WAIT COMMIT   (COMMIT: git commit of
#   the tree, recorded in every chunk, since the tree travels without .git)
# SWEEP_OUT names the folder (default results/sweep), SWEEP_ARGS the sweep's other options.
# Here, after each call: rm -rf results/sweep && cat <files_at>/sweep.tgz* | tar xz
#   (then, once the grid is whole: swarmjax report results/sweep && swarmjax check results/sweep)
# For a dry run elsewhere: SWARMJAX_SKIP_SETUP=1 SWARMJAX_LIVE=<dir> SWEEP_ARGS="--preset smoke"
WAIT=${1:-540}
LIVE=${SWARMJAX_LIVE:-/tmp/live}
export SWEEP_OUT=${SWEEP_OUT:-results/sweep}  # the sweep's folder (results/group-size, say)
# A later call on the same warm machine may run in another PID namespace, where kill -0 cannot see
# the sweep; there a log written in the last 150 s (progress comes every ~90 s) counts as running.
# The sweep's exit status in $LIVE/rc marks it ended in either case.
log_fresh() { [ -f "$LIVE/sweep.log" ] && [ $(($(date +%s) - $(stat -c %Y "$LIVE/sweep.log"))) -lt 150 ]; }
running() {
  [ ! -f "$LIVE/rc" ] && [ -f "$LIVE/pid" ] && { kill -0 "$(cat "$LIVE/pid")" 2>/dev/null || log_fresh; }
}

if running; then
  echo "sweep already running on this warm machine (pid $(cat "$LIVE/pid"))"
else
  if [ -z "$SWARMJAX_SKIP_SETUP" ]; then source benchmarks/device/setup.sh || exit 1; fi
  export SWARMJAX_GIT_COMMIT=${2:-unknown} PYTHONPATH=${PYTHONPATH:+$PYTHONPATH:}$PWD
  mkdir -p "$LIVE/results"
  if [ ! -d "$LIVE/$SWEEP_OUT" ] && [ -d "$SWEEP_OUT" ]; then
    mkdir -p "$(dirname "$LIVE/$SWEEP_OUT")" && cp -r "$SWEEP_OUT" "$LIVE/$SWEEP_OUT"
  fi
  # No sweep runs here now, so a lock in the folder came from another machine, whose pid may
  # be a live process (or this sweep's own) here.
  rm -f "$LIVE/$SWEEP_OUT/.lock"
  rm -f "$LIVE/rc"
  export SWEEP_ARGS
  # shellcheck disable=SC2016  # expanded by the inner shell; SWEEP_ARGS is a list of options
  (cd "$LIVE" && setsid bash -c 'python3 -m swarmjax sweep --out $SWEEP_OUT $SWEEP_ARGS \
     >>sweep.log 2>&1 </dev/null; echo $? >rc' & echo $! >"$LIVE/pid")
  echo "sweep started (pid $(cat "$LIVE/pid")), commit $SWARMJAX_GIT_COMMIT"
fi

start=$(date +%s)
sleep 1
while running && [ $(($(date +%s) - start)) -lt "$WAIT" ]; do sleep 5; done
running && echo "still running after ${WAIT} s" || echo "sweep process ended"
tar czf "$OUT/sweep.tgz" --ignore-failed-read --warning=no-file-removed --warning=no-file-changed \
  --exclude='*.tmp-*' --exclude=.lock --exclude=figures --exclude=report.md \
  --exclude=summary.csv -C "$LIVE" "$SWEEP_OUT"
if [ "$(stat -c %s "$OUT/sweep.tgz")" -gt $((15 * 1024 * 1024)) ]; then
  split -b 15M -d "$OUT/sweep.tgz" "$OUT/sweep.tgz.part-" && rm "$OUT/sweep.tgz"
fi
grep -v -i warp "$LIVE/sweep.log" >"$OUT/sweep.log"
tail -n 25 "$OUT/sweep.log"
ls "$LIVE/$SWEEP_OUT" "$LIVE/$SWEEP_OUT"/.chunks/* 2>/dev/null | tr '\n' ' '
echo
