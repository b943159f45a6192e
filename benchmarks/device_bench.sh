#!/usr/bin/env bash
# One device call: the JAX path on the GPU (10,000 steps; a cheaper-solver variant at 1,000
# steps) and the NumPy + MuJoCo C reference on all the machine's CPU cores, all into $OUT.
# Usage (on the device): bash benchmarks/device_bench.sh <git commit>
source benchmarks/device_setup.sh || exit 1
export SWARMJAX_GIT_COMMIT=${1:-unknown}
timeout 220 python3 benchmarks/bench.py --steps 10000 --batch 2048 --out "$OUT"
timeout 80 python3 benchmarks/bench.py --steps 1000 --batch 8192 --iterations 1 \
  --ls-iterations 1 --out "$OUT"
JAX_PLATFORMS=cpu timeout 100 python3 benchmarks/bench_reference.py --steps 1000 --out "$OUT"
