#!/usr/bin/env bash
# One device call of where the step's time goes at today's defaults, and whether a
# larger batch buys anything now that the step is cheaper. The profile (kernels per control
# step, time by stage, busy share; benchmarks/profile_step.py), the HLO kernel count per control
# step and substep (benchmarks/kernel_count.py), then the 10-robot goal-search rate at STEPS
# steps for each of BATCHES in one process (benchmarks/bench.py). Everything lands in $OUT,
# packed as one archive (the call returns at most 8 files).
# Usage (on the device):
#   bash benchmarks/device/profile.sh <git commit> [STEPS] [BATCHES]
#   defaults: STEPS 3000, BATCHES "8192 16384 32768"
source benchmarks/device/setup.sh || exit 1
export SWARMJAX_GIT_COMMIT=${1:-unknown}
STEPS=${2:-3000}
BATCHES=${3:-8192 16384 32768}
mkdir -p "$OUT/bench"
RUN_LOG=$OUT/profile.log  # run(): benchmarks/device/setup.sh
run 180 python3 -m benchmarks.profile_step --batch 8192 --steps 50 --top 40 \
  --out "$OUT/bench/profile-default.json"
run 90 python3 -m benchmarks.kernel_count --batch 1024 --out "$OUT/bench/kernels-default.json"
# shellcheck disable=SC2086
run 240 python3 -m benchmarks.bench --out "$OUT/bench" --steps "$STEPS" --batch $BATCHES
tar czf "$OUT/bench.tgz" -C "$OUT" bench && rm -r "$OUT/bench"
