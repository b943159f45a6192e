#!/usr/bin/env bash
# One device call (issue 16, 2026-12-21, fifth session) at the committed defaults: issue 16's
# card (the 10-robot goal-search rate at 10,000 steps, batch 32,768) with the NumPy + MuJoCo C
# reference in the same call; one scene of the sweep (goal search at 270 cm, its three
# strategies, 3,000 steps) run as one batch of 30,000 and as three of 10,000 (--chunk 10000);
# the calibration's two one-at-a-time rows that separate the 4-substep lever's parts (4
# substeps at 2 mm, 5 substeps at 3 mm; 20 seeds); the fused camera's thread counts. Most
# important first; everything lands in $OUT, the folders packed in one archive.
# Usage (on the device): bash benchmarks/device_session5.sh <git commit>
source benchmarks/device_setup.sh || exit 1
export SWARMJAX_GIT_COMMIT=${1:-unknown}
mkdir -p "$OUT/bench" "$OUT/calibration"
pack() { tar czf "$OUT/out.tgz" -C "$OUT" bench calibration; }
run 150 python3 benchmarks/bench.py --out "$OUT/bench" --steps 10000 --batch 32768
JAX_PLATFORMS=cpu run 45 python3 benchmarks/bench_reference.py --steps 1000 --out "$OUT/bench"
pack
S="python3 -m swarmjax sweep --experiment goal_search --prey-distance 270 --steps 3000 --no-report"
run 90 $S --out /tmp/scene-together
run 90 $S --out /tmp/scene-apart --chunk 10000
C="python3 -m swarmjax calibrate --variants defaults --seeds 0-19"
run 120 $C --out "$OUT/calibration/substeps4-margin2" --physics substeps=4 --physics contact_margin=0.002
pack
run 120 $C --out "$OUT/calibration/substeps5-margin3" --physics substeps=5 --physics contact_margin=0.003
pack
run 90 python3 benchmarks/camera_variants.py --batch 32768 --out "$OUT/bench" --only \
  "as committed" "fused" "fused, 256 threads" "fused, 64 threads" "fused, 32 threads"
pack
