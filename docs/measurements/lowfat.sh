#!/usr/bin/env bash
# The networks on a forward-scattering, weakly absorbing medium (issue 15): lowfatmilk's default table (64x100x32x16,
# 50 000 photons, grid to 1030 mfp, calibrated on the thick-sphere fixture with lowfatmilk at 64^2), trained with
# msnet-train's defaults plus FLAGS for each training seed; prints each channel's decoded-table linear rel. L2 and,
# with RENDER=1, the networks' order-3+ render of that scene against the full table's (64^2, 512 frames, same seed).
# Usage: docs/measurements/lowfat.sh [SEEDS] [OUT_DIR] [FLAGS...]
#        (defaults "1 2 3", out/lowfat; the table takes ~5 minutes of walks and calibration, each training 30-90 s,
#        on 2 cores after `cargo build --release`; a run with other FLAGS needs its own OUT_DIR or a copy of its table)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release; S=$ROOT/fixtures/scenes
SEEDS=${1:-1 2 3}; OUT=${2:-$ROOT/out/lowfat}; shift $(( $# > 2 ? 2 : $# )); FLAGS=("$@")
mkdir -p "$OUT"; cd "$OUT"
python3 -c "
import json
s = json.load(open('$S/thick-sphere.json')); s['medium']['material'] = 'lowfatmilk'
s['camera']['width'] = s['camera']['height'] = 64
json.dump(s, open('scene64.json', 'w'))"
[ -f table/table.json ] || $B/msnet-precompute --scene scene64.json --grid 64x100x32x16 --photons 50000 --out table > /dev/null 2>&1
if [ "${RENDER:-0}" = 1 ] && [ ! -f table3.json ]; then
  $B/msnet-render --scene scene64.json --ms table --table table --orders 3+ --spp 512 --seed 3 --out table3.exr > /dev/null
fi
for seed in $SEEDS; do
  w=w-$seed
  [ -f $w/weights.msnn ] || $B/msnet-train --table table --out $w --seed $seed "${FLAGS[@]}" > $w.log 2>&1
  render=""
  if [ "${RENDER:-0}" = 1 ]; then
    $B/msnet-render --scene scene64.json --ms network --weights $w/weights.msnn --orders 3+ --spp 512 --seed 3 \
      --out net-$seed.exr --compare-to table3.exr > /dev/null
    render=$(python3 -c "
import json
n = json.load(open('net-$seed.json')); t = json.load(open('table3.json'))
r = [a / b for a, b in zip(n['terms']['order3plus']['mean-rgb'], t['terms']['order3plus']['mean-rgb'])]
print('; render against the table: rel. RMSE %.4f, networks / table %s' % (n['rel-rmse-vs-compare'], ' / '.join('%.3f' % v for v in r)))")
  fi
  python3 -c "
import json
m = json.load(open('$w/weights.json'))
print('seed $seed: decoded-table rel. L2 ' + ' / '.join('%.2f' % (100 * c['table-rel-l2-linear']) for c in m['channels']) + ' %' + '$render')"
  grep "trained in" $w.log
done
