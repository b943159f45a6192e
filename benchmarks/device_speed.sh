#!/usr/bin/env bash
# One device call for issue 16: the 10-robot goal-search rate at 10,000 steps (batch 8,192) with
# every contact row (--max-contacts 0, the physics before 2026-12-16) and with K rows
# (Physics.max_contacts=K; the default is 8), the written-in-advance equivalence rule between the
# default physics and the other one (benchmarks/equivalence.py), the NumPy + MuJoCo C reference
# on the machine's CPU cores, and the kernels per control step from the compiled program. Most
# important first: a call cut short keeps what finished. Everything lands in $OUT.
# Usage (on the device): bash benchmarks/device_speed.sh <git commit> [K] [STEPS]   (K other
# than 8: the equivalence and the kernel count compare it against the default 8)
# (STEPS: the rate runs' horizon, 10,000 by default; the cost per trial-step does not depend on
# it: 1.54 us at 300 steps against 1.53 at 10,000 on an H200, NOTES.)
source benchmarks/device_setup.sh || exit 1
export SWARMJAX_GIT_COMMIT=${1:-unknown}
K=${2:-8}
STEPS=${3:-10000}
mkdir -p "$OUT/bench"
run() { local limit=$1; shift; echo "== $*" | tee -a "$OUT/speed.log"
        timeout "$limit" "$@" 2>&1 | grep -v -i warp | tee -a "$OUT/speed.log"; }
B="python3 benchmarks/bench.py --out $OUT/bench --steps $STEPS --batch 8192"
run 170 $B --max-contacts 0
run 170 $B --max-contacts "$K"
JAX_PLATFORMS=cpu run 45 python3 benchmarks/bench_reference.py --steps 1000 --out "$OUT/bench"
OTHER=$([ "$K" = 8 ] && echo 0 || echo "$K")
run 120 python3 benchmarks/equivalence.py --physics "max_contacts=$OTHER" --seeds 500 --out "$OUT/bench"
run 60 python3 benchmarks/kernel_count.py --batch 1024 --physics "max_contacts=$OTHER" \
  --out "$OUT/bench/kernels.json"
