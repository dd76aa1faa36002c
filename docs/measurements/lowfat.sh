#!/usr/bin/env bash
# The networks' decoded-table error (and optionally their order-3+ render) on lowfat milk's tables.
# A forward-scattering, weakly absorbing medium (issue 15). By default the table of the thick-sphere fixture in lowfat
# milk (64x100x32x16, 50 000 photons, sized to the sphere: 210 / 247 / 287 mfp, with the sphere's boundary
# calibration); with MATERIAL_GRID=1 lowfatmilk's own default table instead (the same grid to 1030 mfp, no
# calibration, so no renders). Trains with msnet-train's defaults plus FLAGS for each training seed; prints each
# channel's decoded-table linear rel. L2 and energy rel. L1 and, with RENDER=1, the networks' order-3+ render of that
# scene against the full table's (64^2, 512 frames, same seed).
# Measured (commit 4ed7343, the Huber ln-J loss, msnet_train::FAR_HUBER): MATERIAL_GRID=1 seeds 1 / 2 4.16 / 4.27 /
# 4.45, 4.70 / 4.59 / 4.66 % (energy L1 3.29 / 3.16 / 2.87, 3.19 / 3.08 / 2.97 %).
# Measured (commit f113e30, the polar input map, the L2 loss): MATERIAL_GRID=1 4.4 / 4.7 / 4.6, 5.2 / 4.2 / 5.2, 4.0 /
# 4.3 / 4.6 % (energy L1 3.8 / 3.7 / 3.3, 3.9 / 3.6 / 3.7, 3.9 / 3.5 / 3.5 %); RENDER=1 5.4 / 5.2 / 5.9, 5.9 / 5.3 /
# 5.1, 6.1 / 5.1 / 4.9 %, render 0.132 / 0.127 / 0.110 (with --batch 256, seed 1: 6.5 / 6.2 / 6.3 %, 0.151).
# The far regime's shares re-measured with the polar map (commit ace09e5, RENDER=1, seed 1 unless said): --energy 0
# 0.310 (L2 5.0 / 5.4 / 5.2 %, energy L1 19 / 15 / 10 %); --energy 0.5 0.102 (6.6 / 6.2 / 6.3 %); --emphasis-refresh 0
# 0.112 (6.2 / 5.6 / 6.3 %); both 0.097 (6.6 / 5.8 / 6.4 %); --emphasis-refresh 300, seeds 1 / 2 / 3, 0.087 / 0.145 /
# 0.121 (mean 0.118 against the default's 0.123); --energy 0.5 on seeds 2 / 3: 0.087 / 0.108 (L2 6.3 / 5.4 / 5.2,
# 6.3 / 5.4 / 5.9 %), so 0.5 became the far regime's default (MATERIAL_GRID=1, seed 1: 4.4 / 5.5 / 5.0 %).
# Measured (commit ce3bd0c, square-root inputs, 40 000 iterations and 30 % energy draws on these far-reaching grids):
# MATERIAL_GRID=1, seeds 1 / 2 / 3: 4.4 / 5.1 / 5.5, 4.7 / 4.8 / 5.5, 4.0 / 5.0 / 5.1 % (energy L1 4.5 / 4.5 / 4.1,
# 4.4 / 4.0 / 4.4, 4.5 / 4.3 / 3.6 %); RENDER=1 (the scene table): L2 9.2 / 6.3 / 6.8, 6.8 / 7.3 / 6.3,
# 8.0 / 6.1 / 7.4 %, render 0.151 / 0.194 / 0.204. The 20 000 iterations before it (`--iterations 20000`):
# 7.3 / 7.5 / 6.8, 6.3 / 6.2 / 7.2, 5.6 / 9.6 / 6.7 %; the scene table 16.1 / 10.0 / 9.0, 9.7 / 9.6 / 8.7,
# 10.3 / 10.1 / 8.5 %, render 0.251 / 0.201 / 0.210 (no energy draws, `--energy 0`, seed 1: 7.7 / 7.8 / 8.8 %,
# render 0.54).
# Usage: docs/measurements/lowfat.sh [SEEDS] [OUT_DIR] [FLAGS...]
#        (defaults "1 2 3", out/lowfat or out/lowfat-material; the table takes ~5 minutes, each training ~130 s, on 2
#        cores after `cargo build --release`; a run with other FLAGS needs its own OUT_DIR or a copy of its table)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release; S=$ROOT/fixtures/scenes
MATERIAL_GRID=${MATERIAL_GRID:-0}
DEFAULT_OUT=$ROOT/out/lowfat; [ "$MATERIAL_GRID" = 1 ] && DEFAULT_OUT=$ROOT/out/lowfat-material
SEEDS=${1:-1 2 3}; OUT=${2:-$DEFAULT_OUT}; shift $(( $# > 2 ? 2 : $# )); FLAGS=("$@")
if [ "$MATERIAL_GRID" = 1 ] && [ "${RENDER:-0}" = 1 ]; then echo "RENDER=1 needs the scene table (MATERIAL_GRID=0)" >&2; exit 2; fi
mkdir -p "$OUT"; cd "$OUT"
python3 -c "
import json
s = json.load(open('$S/thick-sphere.json')); s['medium']['material'] = 'lowfatmilk'
s['camera']['width'] = s['camera']['height'] = 64
json.dump(s, open('scene64.json', 'w'))"
if [ "$MATERIAL_GRID" = 1 ]; then
  [ -f table/table.json ] || $B/msnet-precompute --material lowfatmilk --grid 64x100x32x16 --photons 50000 \
    --calibration-photons 0 --out table > /dev/null 2>&1
else
  [ -f table/table.json ] || $B/msnet-precompute --scene scene64.json --grid 64x100x32x16 --photons 50000 --out table > /dev/null 2>&1
fi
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
l1 = ' / '.join('%.2f' % (100 * c['table-energy-rel-l1']) for c in m['channels'] if c.get('table-energy-rel-l1') is not None)
print('seed $seed: decoded-table rel. L2 ' + ' / '.join('%.2f' % (100 * c['table-rel-l2-linear']) for c in m['channels']) + ' %'
      + (', energy rel. L1 ' + l1 + ' %' if l1 else '') + '$render')"
  grep "trained in" $w.log
done
