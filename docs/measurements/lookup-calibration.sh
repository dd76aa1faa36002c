#!/usr/bin/env bash
# Order-3+ bias per fixture with k calibrated by the table's cell averages against the renderer's lookup.
# The boundary calibration's evaluation rule: order-3+ fast / path tracer per fixture, with k fitted by the table's
# cell averages (before) and by the renderer's multilinear lookup (after, what msnet-precompute stores), on the same
# table and the same seeds. The cell-rule k comes from the calibration example (its own 200k-photon half-space run).
# Usage: docs/measurements/lookup-calibration.sh [OUT_DIR]   (after `cargo build --release`; about 6 minutes)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release; S=$ROOT/fixtures/scenes
OUT=${1:-$ROOT/out/lookup-calibration}; mkdir -p "$OUT"; cd "$OUT"
(cd "$ROOT" && cargo build --release -q -p msnet-table --example boundary_calibration)
EX=$ROOT/target/release/examples/boundary_calibration
for s in ${SCENES:-thick-sphere thick-box milk-sphere forward-box}; do
  [ -f $s-table/table.json ] || $B/msnet-precompute --scene $S/$s.json --out $s-table --grid 32x50x16x8 --photons 40000 > /dev/null 2>&1
  [ -f pt-$s.json ] || $B/msnet-render --scene $S/$s.json --method pt --orders 3+ --spp 4096 --out pt-$s.exr > /dev/null
  K_CELLS=$($EX --table $s-table | sed -n 's/^channel [0-2]: k = \([0-9.]*\) .*/\1/p' | paste -sd,)
  K_LOOKUP=$(python3 -c "import json; print(','.join(f'{k:.4f}' for k in json.load(open('$s-table/table.json'))['boundary-calibration']['k']))")
  for rule in cells lookup; do
    K=$K_CELLS; [ $rule = lookup ] && K=$K_LOOKUP
    $B/msnet-render --scene $S/$s.json --orders 3+ --ms table --table $s-table --boundary-k $K --spp 256 --seed 7 --out f-$s-$rule.exr --reference pt-$s.exr > /dev/null
    python3 - $s $rule $K <<'PY'
import json, sys
s, rule, k = sys.argv[1:4]
d = json.load(open(f'f-{s}-{rule}.json')); r = json.load(open(f'pt-{s}.json'))
a = d['terms']['order3plus']['mean-rgb']; b = r['terms']['order3plus']['mean-rgb']
regions = {n: round(v['order3plus']['ratio'], 3) for n, v in d['regions'].items()}
print(f"{s:13s} {rule:7s} k {k:22s} fast/pt R,G,B {[round(x / y, 3) for x, y in zip(a, b)]} regions {regions} rel-rmse {d['rel-rmse']:.4f}")
PY
  done
done
