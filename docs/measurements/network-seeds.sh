#!/usr/bin/env bash
# How far the networks' order-3+ render is from the full table's, per training seed (whole milk, thick sphere).
# The thick sphere's table
# (32x50x16x8, 40k photons, as the default pipeline), its order-3+ render at 64^2 (512 frames, render seed 3), and
# for each training seed the networks' render with the same render seed, compared with --compare-to (the report's
# relative RMSE) and per channel (mean over the image, networks / table).
# BOUNDARY is msnet-render's --ms-boundary for both renders: `infinite` (the paper's model) isolates the networks'
# own error from its amplification by the image sources' subtraction (J_real - J_image): at 10 000 iterations,
# seeds 1 / 2, images 0.1072 / 0.0805 but infinite 0.0225 / 0.0206.
# Usage: docs/measurements/network-seeds.sh [ITERATIONS] [SEEDS] [OUT_DIR] [BOUNDARY]   (defaults 10000, "1 2 3",
#        out/network-seeds, images; about 1 minute per seed at 10000 iterations on 2 cores, after `cargo build --release`)
#        TRAIN_FLAGS (environment) are added to msnet-train's command line, e.g. TRAIN_FLAGS="--emphasis 0.97";
#        give such a run its own OUT_DIR (the weights are cached there by iterations and seed).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release; S=$ROOT/fixtures/scenes
ITER=${1:-10000}; SEEDS=${2:-1 2 3}; OUT=${3:-$ROOT/out/network-seeds}; BOUNDARY=${4:-images}; mkdir -p "$OUT"; cd "$OUT"
python3 -c "
import json
s = json.load(open('$S/thick-sphere.json')); s['camera']['width'] = s['camera']['height'] = 64
json.dump(s, open('scene64.json', 'w'))"
[ -f table/table.json ] || $B/msnet-precompute --scene $S/thick-sphere.json --out table --grid 32x50x16x8 --photons 40000 > /dev/null 2>&1
T=table3-$BOUNDARY
[ -f $T.json ] || $B/msnet-render --scene scene64.json --ms table --table table --orders 3+ --spp 512 --seed 3 \
  --ms-boundary $BOUNDARY --out $T.exr > /dev/null
for seed in $SEEDS; do
  w=w-$ITER-$seed
  [ -f $w/weights.msnn ] || $B/msnet-train --table table --out $w --seed $seed --iterations $ITER ${TRAIN_FLAGS:-} > /dev/null 2>&1
  $B/msnet-render --scene scene64.json --ms network --weights $w/weights.msnn --orders 3+ --spp 512 --seed 3 \
    --ms-boundary $BOUNDARY --out net-$ITER-$seed-$BOUNDARY.exr --compare-to $T.exr > /dev/null
  python3 - $ITER $seed $BOUNDARY <<'PY'
import json, sys
it, seed, boundary = sys.argv[1:4]
n = json.load(open(f'net-{it}-{seed}-{boundary}.json')); t = json.load(open(f'table3-{boundary}.json'))
w = json.load(open(f'w-{it}-{seed}/weights.json'))
ratio = [a / b for a, b in zip(n['terms']['order3plus']['mean-rgb'], t['terms']['order3plus']['mean-rgb'])]
l2 = ' / '.join(f"{100 * c['table-rel-l2-linear']:.2f}" for c in w['channels'])
l1 = ' / '.join(f"{100 * c['table-energy-rel-l1']:.2f}" for c in w['channels'] if c.get('table-energy-rel-l1') is not None)
print(f"{boundary} model, {it} iterations, seed {seed}: rel. RMSE against the table {n['rel-rmse-vs-compare']:.4f}, networks / table "
      + ' / '.join(f'{r:.3f}' for r in ratio) + f"; decoded-table rel. L2 {l2} %" + (f", energy rel. L1 {l1} %" if l1 else ""))
PY
done
