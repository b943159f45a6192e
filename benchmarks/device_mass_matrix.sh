#!/usr/bin/env bash
# One device call for issue 16's mass-matrix levers: the rollout's rate at STEPS (10 robots, goal
# search, batch 8,192) with MJX's own step (mass_matrix="recomputed", transmission="mjx"), then
# the default (since 2026-12-20: mass_matrix="diagonal", transmission="planar") and the
# written-in-advance equivalence rule for it against MJX's own step (benchmarks/equivalence.py),
# then "diagonal" with MJX's transmission and "constant", one substep of each (mjx_variants.py)
# and the kernels per control step. Most important first; each piece runs only while BUDGET
# seconds (from this script's start) leave it room, so a call that began with other work still
# ends inside its limit. Everything lands in $OUT.
# Usage (on the device, after benchmarks/device_setup.sh):
#   bash benchmarks/device_mass_matrix.sh [BUDGET] [STEPS] [COMMIT]   (defaults 300, 3000)
# COMMIT goes into every JSON: the tree that travels may carry a stale .git (2026-12-20).
BUDGET=${1:-300}
STEPS=${2:-3000}
[ -n "$3" ] && export SWARMJAX_GIT_COMMIT=$3
mkdir -p "$OUT/bench"
piece() {  # piece SECONDS_NEEDED COMMAND...: runs it if that many seconds are left
  local need=$1; shift
  local left=$((BUDGET - SECONDS))
  if [ "$left" -lt "$need" ]; then echo "== skipped (${left} s left): $*" | tee -a "$OUT/speed.log"; return; fi
  echo "== $*" | tee -a "$OUT/speed.log"
  timeout "$left" "$@" 2>&1 | grep -v -i warp | tee -a "$OUT/speed.log"
}
B="python3 benchmarks/bench.py --out $OUT/bench --batch 8192 --steps $STEPS"
MJX_OWN="--mass-matrix recomputed --transmission mjx"
piece 60 $B $MJX_OWN
piece 60 $B
piece 90 python3 benchmarks/equivalence.py --physics mass_matrix=recomputed \
  --physics transmission=mjx --seeds 500 --out "$OUT/bench"
piece 60 $B --transmission mjx
piece 60 $B --mass-matrix constant
piece 45 python3 benchmarks/mjx_variants.py --batch 8192 --substeps 20 --only \
  "MJX's own step" "constant mass matrix, MJX's transmission" \
  "diagonal mass matrix, MJX's transmission" "diagonal, planar transmission (default)"
piece 30 python3 benchmarks/kernel_count.py --batch 1024 --physics mass_matrix=recomputed \
  --physics transmission=mjx --out "$OUT/bench/kernels-mjx-own-step.json"
