#!/usr/bin/env bash
# How far table-floor.sh's tables and networks are from a converged table, by their order-3+ renders.
# The order-3+ fields of table-floor.sh's tables and networks against a converged one: the thick sphere's whole-milk
# table at the paper's resolution (64x100x32x16) with 400 000 photons ("tfine"), issue 15's "networks within 3 % of
# the full table" asked against a reference that is not itself 0.05 from the truth. Every render is order 3+ with the
# image model, 64^2, FRAMES frames, render seed 3, and the same boundary parameters (the pipeline table t40k-1's k, no
# tilt blend, no incidence scale), so each pair differs by its field alone: the boundary calibration depends on the
# grid it is fitted through (tfine's own: k 0.606 / 0.596 / 0.614, t40k-1's 0.647 / 0.652 / 0.634). Measured (recorded
# in commit afc2418, FRAMES=2048), rel. RMSE against tfine: the pipeline-size tables (32x50x16x8) t40k-1 / t40k-2
# 0.038 / 0.047, t400k-3 / t400k-4 0.031 / 0.021; the networks trained on t40k-1 (msnet-train's defaults, seeds 1 / 2
# / 3) 0.065 / 0.073 / 0.052 with the signed square-root input map, about twice as far from the converged field as the
# table they learnt (with --iterations 40000, not run here: 0.075 / 0.050 / 0.059 at a decoded-table L2 of 2 %). With
# the polar inputs and 40 000 steps of 256 cells (commit dedaa62): 0.041 / 0.035 / 0.031 (seeds 4 / 5, trained on
# t40k-1 with --seed: 0.046 / 0.049); polar inputs with 10 000 steps of 1024: 0.062 / 0.043 / 0.040 / 0.045 / 0.061.
# The same defaults trained on the 400 000-photon table t400k-3 (w400-1 / 2 / 3, commit b95eee7): 0.024 / 0.018 /
# 0.024, closer to the converged field than the table they learnt (0.031).
# Usage: docs/measurements/fine-reference.sh [FRAMES] [OUT_DIR]   (defaults 2048, out/table-floor; runs
#        table-floor.sh first where its tables are missing; the fine table takes ~3 minutes on 2 cores (its walks
#        116 s, its calibration 43 s), each render 8-15 s)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release; S=$ROOT/fixtures/scenes
FRAMES=${1:-2048}; OUT=${2:-$ROOT/out/table-floor}
[ -f "$OUT/w400-3/weights.msnn" ] || "$ROOT/docs/measurements/table-floor.sh" "$FRAMES" "$OUT" > /dev/null
cd "$OUT"
[ -f tfine/table.json ] || $B/msnet-precompute --scene $S/thick-sphere.json --out tfine --grid 64x100x32x16 \
  --photons 400000 --seed 5 > tfine.log 2>&1
K=$(python3 -c "
import json
print(','.join('%.6f' % k for k in json.load(open('t40k-1/table.json'))['boundary-calibration']['k']))")
R=(--scene scene64.json --orders 3+ --spp "$FRAMES" --ms-boundary images --seed 3 --boundary-k "$K" --tilt-blend 0,0,0
   --no-incidence-scale)
source_of() { case $1 in w-*|w400-*) echo "--ms network --weights $1/weights.msnn";; *) echo "--ms table --table $1";; esac; }
[ -f fixed-tfine-$FRAMES.json ] || $B/msnet-render "${R[@]}" $(source_of tfine) --out fixed-tfine-$FRAMES.exr > /dev/null 2>&1
for s in t40k-1 t40k-2 t400k-3 t400k-4 w-1 w-2 w-3 w400-1 w400-2 w400-3; do
  out=fixed-$s-vs-tfine-$FRAMES
  [ -f $out.json ] || $B/msnet-render "${R[@]}" $(source_of $s) --out $out.exr --compare-to fixed-tfine-$FRAMES.exr \
    > /dev/null 2>&1
  python3 -c "
import json
m = json.load(open('$out.json'))
print('$s vs tfine: rel. RMSE %.4f  (order-3+ mean %s)' % (m['rel-rmse-vs-compare'],
      ' / '.join('%.5f' % v for v in m['terms']['order3plus']['mean-rgb'])))"
done
