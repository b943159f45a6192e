#!/usr/bin/env bash
# One device call of the full grid (issue 19). The sweep runs in the background
# (benchmarks/device_sweep.sh) and survives between calls while the machine stays warm; each call
# waits up to WAIT seconds on it and packs what is done into $OUT/sweep.tgz. On a machine's first
# call, before the sweep starts and with the GPU to themselves, two optional groups of runs:
# - GRID_BENCH=1: issue 16's headline, the 10-robot goal-search rate at 10,000 steps (batch
#   8,192, default physics), the camera's layouts (benchmarks/camera_variants.py), and three
#   rates at 3,000 steps in the same call: the default, the fused camera and the closed-form
#   contact rows (about six minutes with the setup); the NumPy + MuJoCo C reference then runs on
#   all CPU cores beside the sweep, once its first compile is done;
# - GRID_EQUIVALENCE=1: issue 16's equivalence rule for the fused camera and the closed-form
#   contact rows (about 90 s each; run beside the sweep on 2026-12-21, both ran past 150 s).
# Everything lands in $OUT (bench/, bench.log, sweep.tgz).
# Usage (on the device): [GRID_BENCH=1] [GRID_EQUIVALENCE=1] bash benchmarks/device_grid.sh WAIT COMMIT
WAIT=${1:-480}
LIVE=${SWARMJAX_LIVE:-/tmp/live}
mkdir -p "$LIVE" "$OUT/bench"
# MuJoCo Warp's notices carry the word; no variant or run named here does.
quiet() { grep -v -i warp | tee -a "$OUT/bench.log"; }
if [ ! -f "$LIVE/bench.done" ]; then
  source benchmarks/device_setup.sh || exit 1
  export SWARMJAX_GIT_COMMIT=${2:-unknown} SWARMJAX_SKIP_SETUP=1
  if [ "${GRID_BENCH:-0}" = 1 ]; then
    timeout 200 python3 benchmarks/bench.py --out "$OUT/bench" --batch 8192 --steps 10000 2>&1 \
      | quiet
    timeout 150 python3 benchmarks/camera_variants.py --batch 8192 --out "$OUT/bench" 2>&1 | quiet
    for lever in "" "--camera fused" "--constraint planar"; do
      # shellcheck disable=SC2086  # $lever is a list of options
      timeout 90 python3 benchmarks/bench.py --out "$OUT/bench" --batch 8192 --steps 3000 \
        $lever 2>&1 | quiet
    done
  fi
  if [ "${GRID_EQUIVALENCE:-0}" = 1 ]; then
    for lever in camera=fused constraint=planar; do
      timeout 150 python3 benchmarks/equivalence.py --physics $lever --seeds 500 \
        --out "$OUT/bench" 2>&1 | quiet
    done
  fi
  touch "$LIVE/bench.done"
  if [ "${GRID_BENCH:-0}" = 1 ]; then
    (sleep 60; JAX_PLATFORMS=cpu timeout 120 python3 benchmarks/bench_reference.py --steps 1000 \
       --out "$OUT/bench" >>"$OUT/bench.log" 2>&1) &
  fi
else
  export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 SWARMJAX_SKIP_SETUP=1
fi
bash benchmarks/device_sweep.sh "$WAIT" "$2"
wait
