#!/usr/bin/env bash
# One device call of the full grid (issue 19) that, on a machine's first call, measures issue 16's
# headline first: the 10-robot goal-search rate at 10,000 steps (batch 8,192, default physics)
# and the camera's layouts (benchmarks/camera_variants.py, the fused kernel's among them: about
# a minute and a half), then three rates at 3,000 steps in the same call: the default, the
# closed-form contact rows and the fused camera (about three minutes). Then the sweep starts
# (benchmarks/device_sweep.sh), and the NumPy + MuJoCo C reference runs on all CPU cores beside
# it once the sweep's first compile is done. The second call on the same warm machine runs
# issue 16's equivalence rule for the two levers beside the running sweep (about five minutes,
# so give it WAIT under about 250), later calls only wait on the sweep. Everything lands in
# $OUT (bench/, bench.log, sweep.tgz).
# GRID_BENCH=0 leaves these measurements out (the sweep's own tables time the same setup at
# 10,000 steps), for when the session's device time barely holds the grid; the reference still
# runs beside it.
# Usage (on the device): [GRID_BENCH=0] bash benchmarks/device_grid.sh WAIT COMMIT
WAIT=${1:-480}
LIVE=${SWARMJAX_LIVE:-/tmp/live}
mkdir -p "$LIVE" "$OUT/bench"
if [ ! -f "$LIVE/bench.done" ]; then
  source benchmarks/device_setup.sh || exit 1
  export SWARMJAX_GIT_COMMIT=${2:-unknown} SWARMJAX_SKIP_SETUP=1
  if [ "${GRID_BENCH:-1}" != 0 ]; then
    timeout 200 python3 benchmarks/bench.py --out "$OUT/bench" --batch 8192 --steps 10000 2>&1 \
      | grep -v -i warp | tee "$OUT/bench.log"
    timeout 150 python3 benchmarks/camera_variants.py --batch 8192 --out "$OUT/bench" 2>&1 \
      | grep -v -i warp | tee -a "$OUT/bench.log"
    # The default, the closed-form contact rows (Physics.constraint="planar") and the fused
    # camera (Physics.camera="fused") in the same call (benchmarks/NOTES.md, "Closed-form rows",
    # "The fused camera").
    for lever in "" "--camera fused" "--constraint planar"; do
      # shellcheck disable=SC2086  # $lever is a list of options
      timeout 90 python3 benchmarks/bench.py --out "$OUT/bench" --batch 8192 --steps 3000 \
        $lever 2>&1 | grep -v -i warp | tee -a "$OUT/bench.log"
    done
  fi
  touch "$LIVE/bench.done"
  (sleep 60; JAX_PLATFORMS=cpu timeout 120 python3 benchmarks/bench_reference.py --steps 1000 \
     --out "$OUT/bench" >>"$OUT/bench.log" 2>&1) &
else
  export PYTHONPATH=/tmp/site:$PWD PYTHONUNBUFFERED=1 SWARMJAX_SKIP_SETUP=1 \
    SWARMJAX_GIT_COMMIT=${2:-unknown}
  if [ "${GRID_BENCH:-1}" != 0 ] && [ ! -f "$LIVE/equivalence.done" ]; then
    touch "$LIVE/equivalence.done"
    # Issue 16's equivalence rule for both levers, beside the running sweep (whose process holds
    # most of the GPU's memory: these allocate as they go).
    for lever in camera=fused constraint=planar; do
      XLA_PYTHON_CLIENT_PREALLOCATE=false timeout 150 python3 benchmarks/equivalence.py \
        --physics $lever --seeds 500 --out "$OUT/bench" 2>&1 | grep -v -i warp \
        | tee -a "$OUT/bench.log"
    done
  fi
fi
bash benchmarks/device_sweep.sh "$WAIT" "$2"
wait
