#!/usr/bin/env bash
# One device call of the full-grid sweep (issue 5): resumes results/sweep (which travels with the
# working tree), stops cleanly between chunks before SECONDS (a KILL 60 s later is the backstop),
# then packs the folder, chunks of setups in progress included, into $OUT/sweep.tgz, to be
# unpacked at the repository root here.
# Usage (on the device): bash benchmarks/device_sweep.sh <seconds> <git commit of the tree>
source benchmarks/device_setup.sh || exit 1
mkdir -p results/sweep
LIMIT=${1:-480}
export SWARMJAX_GIT_COMMIT=${2:-unknown}  # recorded in every chunk (the tree travels without .git)
timeout -s KILL $((LIMIT + 60)) python3 -m swarmjax sweep --out results/sweep --time-limit "$LIMIT" 2>&1 \
  | grep -v -i warp | tee "$OUT/sweep.log"
tar czf "$OUT/sweep.tgz" results/sweep
ls -la results/sweep results/sweep/.chunks/* 2>/dev/null | tee -a "$OUT/sweep.log"
