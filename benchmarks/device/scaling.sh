#!/usr/bin/env bash
# One device call of the cost against the group size, then the headline rate: the scaling
# benchmark (robot-control-steps/s and memory per trial at each robot count, one process, one
# card), the 10-robot goal search at 10,000 steps and batch 32,768, and the NumPy + MuJoCo C
# reference on the machine's CPU cores. Most important first; everything lands in $OUT as it goes.
# Usage (on the device): bash benchmarks/device/scaling.sh COMMIT [ROBOTS...]
#   (ROBOTS default: 5 10 20 40 80 160 200)
source benchmarks/device/setup.sh || exit 1  # SWARMJAX_SKIP_SETUP: paths and run() only
export SWARMJAX_GIT_COMMIT=${1:-unknown}
shift
ROBOTS=${*:-5 10 20 40 80 160 200}
mkdir -p "$OUT/bench"
RUN_LOG=$OUT/scaling.log  # run(): benchmarks/device/setup.sh
# shellcheck disable=SC2086  # ROBOTS is a list
run 330 python3 -m benchmarks.scaling --robots $ROBOTS --steps 1000 --out "$OUT/bench"
run 150 python3 -m benchmarks.bench --out "$OUT/bench" --steps 10000 --batch 32768
JAX_PLATFORMS=cpu run 60 python3 -m benchmarks.bench_reference --steps 1000 --out "$OUT/bench"
