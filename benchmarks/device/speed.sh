#!/usr/bin/env bash
# One device call of the 10-robot goal-search rate of the default physics at STEPS
# steps (batch $BATCH, 8,192 unless set; 10,000 steps by default), the NumPy + MuJoCo C reference on the
# machine's CPU cores, then the lever: S MJX substeps per control step instead of the default's (timestep
# 0.1/S s), its rate at LEVER_STEPS, the written-in-advance equivalence rule against the default
# (benchmarks/equivalence.py) and its kernels per control step beside the default's; MARGIN
# (m) gives the lever's contacts a margin too (Physics.contact_margin). Most important first: a
# call cut short keeps what finished. Everything lands in $OUT.
# Usage (on the device):
#   bash benchmarks/device/speed.sh <git commit> [S] [STEPS] [LEVER_STEPS] [MARGIN]
#   defaults: S 4, STEPS 10000, LEVER_STEPS 3000, MARGIN 0 (the cost per trial-step does not
#   depend on the horizon: 1.54 us at 300 steps against 1.53 at 10,000 on an H200)
source benchmarks/device/setup.sh || exit 1
export SWARMJAX_GIT_COMMIT=${1:-unknown}
S=${2:-4}
STEPS=${3:-10000}
LEVER_STEPS=${4:-3000}
MARGIN=${5:-0}
DT=$(python3 -c "print(0.1 / $S)")
LEVER="--physics substeps=$S --physics timestep=$DT --physics contact_margin=$MARGIN"
mkdir -p "$OUT/bench"
RUN_LOG=$OUT/speed.log  # run(): benchmarks/device/setup.sh
B="python3 -m benchmarks.bench --out $OUT/bench --batch ${BATCH:-8192}"
run 200 $B --steps "$STEPS"
JAX_PLATFORMS=cpu run 45 python3 -m benchmarks.bench_reference --steps 1000 --out "$OUT/bench"
run 120 $B --steps "$LEVER_STEPS" --substeps "$S" --contact-margin "$MARGIN"
run 180 python3 -m benchmarks.equivalence $LEVER --seeds 500 --out "$OUT/bench"
run 60 python3 -m benchmarks.kernel_count --batch 1024 $LEVER --out "$OUT/bench/kernels.json"
