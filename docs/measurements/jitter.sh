#!/usr/bin/env bash
# How the networks behave between the table's cell centres, with and without jittered training draws.
# msnet_train::NEAR_JITTER's measurement: on a pipeline run's table
# (default: out/pipeline, `cargo xtask pipeline` first), order-3+ renders with fixed boundary parameters (the
# table's k, no tilt blend, no incidence scale: every render differs by its J source alone), 64^2 as the pipeline,
# FRAMES frames, render seed 3, each against the table's render (rel. RMSE, and mean over the image per channel):
#   1. networks trained at the cell centres (--jitter 0, the first training seed) decoded on grids refined along
#      one axis at a time (where between the centres such networks differ from the table's interpolation);
#   2. networks trained with --jitter J for each J in JITTERS and each training seed in SEEDS, evaluated directly
#      and decoded on the table's grid.
# Measured (recorded in commit de2b5e1; the thick sphere's 364 352-photon table, FRAMES=1024), networks / table:
#   decoded on the table's grid 0.998 / 0.993 / 1.000 (0.013); rho x2 0.987 / 0.980 / 0.984 (0.054); rho x4
#   0.985 / 0.976 / 0.979 (0.067); z x2 1.001 / 0.996 / 1.005 (0.028); theta x2, phi x2 as the table's grid.
#   Seeds 1 / 2 / 3, direct (decoded): jitter 0 0.0445 / 0.0246 / 0.0391 (0.013 / 0.022 / 0.027); 0.5 0.0201 /
#   0.0392 / 0.0301 (0.041 / 0.021 / 0.028); 1 0.0292 / 0.0230 / 0.0154 (0.055 / 0.047 / 0.041). Training on two
#   cores, seed 1, the same minutes: 17.6 s at jitter 0 against 28.2 s at 1 (another pair: 21.5 / 27.3 s).
# Usage: docs/measurements/jitter.sh [PIPELINE_DIR] [OUT_DIR] [FRAMES] [SEEDS] [JITTERS]
#        (defaults out/pipeline, out/jitter, 1024, "1 2 3", "0 1"; each training ~25 s, each render ~10 s on
#        2 cores after `cargo build --release`)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release
P=$(cd "${1:-$ROOT/out/pipeline}" && pwd); OUT=${2:-$ROOT/out/jitter}; FRAMES=${3:-1024}
SEEDS=${4:-1 2 3}; JITTERS=${5:-0 1}
mkdir -p "$OUT"; cd "$OUT"
K=$(python3 -c "
import json
print(','.join('%.6f' % k for k in json.load(open('$P/table/table.json'))['boundary-calibration']['k']))")
R=(--scene "$P/scene.json" --orders 3+ --spp "$FRAMES" --seed 3 --ms-boundary images --boundary-k "$K"
   --tilt-blend 0,0,0 --no-incidence-scale)
[ -f table.json ] || $B/msnet-render "${R[@]}" --ms table --table "$P/table" --out table.exr > /dev/null 2>&1
report() {
  python3 -c "
import json
m = json.load(open('$1.json')); t = json.load(open('table.json'))
r = [a / b for a, b in zip(m['terms']['order3plus']['mean-rgb'], t['terms']['order3plus']['mean-rgb'])]
print('$1: rel. RMSE %.4f, networks / table %s' % (m['rel-rmse-vs-compare'], ' / '.join('%.3f' % v for v in r)))"
}
grid=$(python3 -c "
import json
a = json.load(open('$P/table/table.json'))['axes'][0]
print(*[len(a[k]) - 1 for k in ('rho', 'z', 'theta', 'phi')])")
read -r NR NZ NT NP <<< "$grid"
first=$(echo $SEEDS | cut -d' ' -f1); centred=w-jitter0-$first
[ -f $centred/weights.msnn ] || $B/msnet-train --table "$P/table" --out $centred --seed $first --jitter 0 \
  > $centred.log 2>&1
for g in ${NR}x${NZ}x${NT}x${NP} $((2 * NR))x${NZ}x${NT}x${NP} $((4 * NR))x${NZ}x${NT}x${NP} \
         ${NR}x$((2 * NZ))x${NT}x${NP} ${NR}x${NZ}x$((2 * NT))x${NP} ${NR}x${NZ}x${NT}x$((2 * NP)); do
  # A table on grid g only for its axes (the decode takes the grid of --table): a few photons, no calibration.
  [ -f grid-$g/table.json ] || $B/msnet-precompute --scene "$P/scene.json" --grid $g --photons 1024 \
    --calibration-photons 0 --out grid-$g > /dev/null 2>&1
  [ -f decoded-$g.json ] || $B/msnet-render "${R[@]}" --ms decoded --weights $centred/weights.msnn \
    --table grid-$g --out decoded-$g.exr --compare-to table.exr > /dev/null 2>&1
  report decoded-$g
done
for j in $JITTERS; do
  for s in $SEEDS; do
    w=w-jitter$j-$s
    [ -f $w/weights.msnn ] || $B/msnet-train --table "$P/table" --out $w --seed $s --jitter $j > $w.log 2>&1
    [ -f $w.json ] || $B/msnet-render "${R[@]}" --ms network --weights $w/weights.msnn --out $w.exr \
      --compare-to table.exr > /dev/null 2>&1
    [ -f decoded-$w.json ] || $B/msnet-render "${R[@]}" --ms decoded --weights $w/weights.msnn --table "$P/table" \
      --out decoded-$w.exr --compare-to table.exr > /dev/null 2>&1
    report $w; report decoded-$w; grep "trained in" $w.log
  done
done
