#!/usr/bin/env bash
# One device call of the headline rate (10 robots, goal search, 10,000 steps), the
# NumPy + MuJoCo C reference on all CPU cores, the solver A/B, batch sizes, robot counts and the
# per-stage split with XLA's byte counts. Everything lands in $OUT (JSON in $OUT/bench, logs).
# Usage (on the device): bash benchmarks/device/bench.sh <git commit>
source benchmarks/device/setup.sh || exit 1
export SWARMJAX_GIT_COMMIT=${1:-unknown}
B="python3 -m benchmarks.bench --out $OUT/bench"
mkdir -p "$OUT/bench"
# Peak memory bandwidth for the floor estimate: H100 SXM 3.35 TB/s, H200 4.8 TB/s.
nvidia-smi --query-gpu=name --format=csv,noheader | grep -q H200 && PEAK_GBS=4800
run() { local limit=$1; shift; echo "== $*"; timeout "$limit" "$@" 2>&1 | grep -v -i warp; }
# Most important first: a call cut short by the session's device time keeps what finished.
run 260 $B --steps 10000 --batch 8192
JAX_PLATFORMS=cpu run 45 python3 -m benchmarks.bench_reference --steps 1000 --out "$OUT/bench"
run 70 python3 -m benchmarks.stages --batch 8192 --peak-gbs "${PEAK_GBS:-3350}"
run 60 $B --steps 300 --batch 1024 4096 10000
run 70 $B --robots 5 20 40 --r-init 0.7 --steps 100 --batch 2048
run 40 $B --steps 500 --batch 8192 --iterations 4 --ls-iterations 4
