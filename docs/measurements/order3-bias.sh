#!/usr/bin/env bash
# Order-3+ bias of the fast method's boundary models against the path tracer on the fixture scenes.
# (The table in docs/method.md, "How good it is"; first recorded in commit 88fac82.) Per scene a table for the scene
# (32x50x16x8, 40k photons, with its boundary calibration), a 4096-frame path-traced order-3+ reference, and 256-frame
# fast renders with each boundary model (camera sources).
# Usage: docs/measurements/order3-bias.sh [OUT_DIR]   (about 4 minutes on 2 cores, after `cargo build --release`)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release; S=$ROOT/fixtures/scenes
OUT=${1:-$ROOT/out/order3-bias}; mkdir -p "$OUT"; cd "$OUT"
for s in thick-sphere thick-box milk-sphere forward-box thin-slab; do
  [ -f $s-table/table.json ] || $B/msnet-precompute --scene $S/$s.json --out $s-table --grid 32x50x16x8 --photons 40000 > /dev/null 2>&1
  [ -f pt-$s.json ] || $B/msnet-render --scene $S/$s.json --method pt --orders 3+ --spp 4096 --out pt-$s.exr > /dev/null
  for m in infinite images tilted-image; do
    $B/msnet-render --scene $S/$s.json --orders 3+ --ms table --table $s-table --ms-boundary $m --spp 256 --out f-$s-$m.exr --reference pt-$s.exr > /dev/null
    python3 - $s $m <<'PY'
import json, sys
s, m = sys.argv[1:3]
d = json.load(open(f'f-{s}-{m}.json')); r = json.load(open(f'pt-{s}.json'))
a = d['terms']['order3plus']['mean-rgb']; b = r['terms']['order3plus']['mean-rgb']
regions = {k: round(v['order3plus']['ratio'], 3) for k, v in d['regions'].items()}
print(f"{s:13s} {m:13s} fast/pt R,G,B {[round(x / y, 3) for x, y in zip(a, b)]} regions {regions}")
PY
  done
done
