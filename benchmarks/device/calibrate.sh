#!/usr/bin/env bash
# One device call of calibration runs: `swarmjax calibrate` for each variant set named,
# one after the other, in a process session of its own in $LIVE (outside the working tree), so it
# keeps the GPU busy between calls while the machine stays warm. Each call starts the job unless it
# is running, waits up to WAIT seconds (or until it ends), then packs results/calibration as it
# stands (chunks included: a fresh machine resumes from what travelled) into $OUT/calibration.tgz.
#
# Usage (on the device): bash benchmarks/device/calibrate.sh WAIT COMMIT "SET:SEEDS ..." [EXTRA]
#   e.g. bash benchmarks/device/calibrate.sh 560 abc1234 "sensitivity:0-9 compare:0-19"
# Jobs with arguments of their own are separated by ";" (each "SET:SEEDS ARGS...", EXTRA added;
# one such job alone needs no ";"):
#   bash benchmarks/device/calibrate.sh 560 abc1234 "defaults:0-19 --out A; defaults:0-19 --out B"
# Here, after each call: rm -rf results/calibration && tar xzf <files_at>/calibration.tgz
WAIT=${1:-540}
LIVE=${SWARMJAX_LIVE:-/tmp/live-calibration}
JOBS=${3:-"defaults:0-19"}
EXTRA=${4:-}  # more `swarmjax calibrate` arguments for every job (e.g. --vary, --out)
running() { [ ! -f "$LIVE/rc" ] && [ -f "$LIVE/job.log" ] &&
            [ $(($(date +%s) - $(stat -c %Y "$LIVE/job.log"))) -lt 240 ]; }

if running; then
  echo "calibration already running on this warm machine"
else
  if [ -z "$SWARMJAX_SKIP_SETUP" ]; then source benchmarks/device/setup.sh || exit 1; fi
  export SWARMJAX_GIT_COMMIT=${2:-unknown} PYTHONPATH=${PYTHONPATH:+$PYTHONPATH:}$PWD JOBS EXTRA
  mkdir -p "$LIVE/results"
  [ -d "$LIVE/results/calibration" ] || [ ! -d results/calibration ] || cp -r results/calibration "$LIVE/results/"
  rm -f "$LIVE/rc"
  # A job with arguments of its own ends at ";" (also when it is the only one): the words of a
  # list without ";" are jobs only while none of them is an option.
  case $JOBS in *";"*|-*|*" -"*) JOBS="$JOBS;" ;; esac
  # shellcheck disable=SC2016  # expanded by the inner shell
  (cd "$LIVE" && setsid bash -c 'case $JOBS in *";"*) IFS=";" ;; esac
     for job in $JOBS; do
       IFS=" "; set -- $job; [ $# -gt 0 ] || continue; spec=$1; shift
       python3 -m swarmjax calibrate --variants "${spec%%:*}" --seeds "${spec#*:}" "$@" $EXTRA \
         || exit $?
     done >>job.log 2>&1 </dev/null; echo $? >rc' &)
  touch "$LIVE/job.log"  # fresh: a new job is running before it writes its first line
  echo "calibration started: $JOBS, commit $SWARMJAX_GIT_COMMIT"
fi

start=$(date +%s)
for _ in $(seq 20); do [ -f "$LIVE/rc" ] && break; sleep 1; done  # let the job start (or end)
while running && [ $(($(date +%s) - start)) -lt "$WAIT" ]; do sleep 5; done
running && echo "still running after ${WAIT} s" || echo "calibration ended (rc $(cat "$LIVE/rc" 2>/dev/null))"
tar czf "$OUT/calibration.tgz" --ignore-failed-read --warning=no-file-removed \
  --warning=no-file-changed --exclude='*.tmp' -C "$LIVE" results/calibration
grep -v -i warp "$LIVE/job.log" >"$OUT/job.log"
tail -n 30 "$OUT/job.log"
