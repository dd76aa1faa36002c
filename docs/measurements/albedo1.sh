#!/usr/bin/env bash
# The fast method's order 3+ against the path tracer's in a non-absorbing sphere many mfp across.
# DESIGN.md §8's stiff case (msnet-render warns there): an albedo-1, g = 0 sphere of radius 1 with sigma_s = SIGMA
# (mfp per scene unit), seen as the thick-sphere fixture without its floor at SIZE^2 pixels; tables of PHOTONS photons
# (32x50x16x8, with the sphere calibration) for training-free fast renders (full table, image model, 256 frames)
# against a path-traced reference of 150 s. Measured (recorded in commit 916e583): SIGMA 100, SIZE 16, 20 000 photons,
# table seeds 1 / 2: fast/PT 0.968 / 0.982; SIGMA 30, SIZE 64: 0.986 (one table). With 2 000-8 000 photons the same
# case gave 0.83-1.43.
# Usage: docs/measurements/albedo1.sh [SIGMA] [SIZE] [PHOTONS] [TABLE_SEEDS] [OUT_DIR]
#        (defaults 100, 16, 20000, "1 2", out/albedo1; about 2 minutes per table at SIGMA 100 and 3 minutes of
#        path tracing, on 2 cores after `cargo build --release`)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release; S=$ROOT/fixtures/scenes
SIGMA=${1:-100}; SIZE=${2:-16}; PHOTONS=${3:-20000}; SEEDS=${4:-1 2}; OUT=${5:-$ROOT/out/albedo1}
mkdir -p "$OUT"; cd "$OUT"
python3 - $SIGMA $SIZE <<PY
import json, sys
sigma, size = float(sys.argv[1]), int(sys.argv[2])
s = json.load(open('$S/thick-sphere-nofloor.json'))
s['camera']['width'] = s['camera']['height'] = size
s['medium'] = {'sigma_s': [sigma] * 3, 'sigma_a': [0, 0, 0], 'g': 0.0,
               'boundary': s['medium']['boundary'], 'interface': 'index_matched'}
json.dump(s, open(f'scene-{sys.argv[1]}-{size}.json', 'w'))
PY
SC=scene-$SIGMA-$SIZE.json; P=pt-$SIGMA-$SIZE
[ -f $P.json ] || $B/msnet-render --scene $SC --method pt --orders 3+ --spp 100000000 --time-budget 150 --out $P.exr > /dev/null
for seed in $SEEDS; do
  T=table-$SIGMA-$PHOTONS-$seed
  [ -f $T/table.json ] || $B/msnet-precompute --scene $SC --out $T --grid 32x50x16x8 --photons $PHOTONS --seed $seed > /dev/null 2>&1
  F=fast-$SIGMA-$SIZE-$PHOTONS-$seed
  $B/msnet-render --scene $SC --ms table --table $T --orders 3+ --spp 256 --out $F.exr > /dev/null 2>&1
  python3 -c "
import json
f = json.load(open('$F.json'))['terms']['order3plus']['mean']; p = json.load(open('$P.json'))['terms']['order3plus']['mean']
print(f'sigma_s $SIGMA, $SIZE^2, $PHOTONS photons, table seed $seed: order 3+ fast {f:.5g}, path tracer {p:.5g}, ratio {f / p:.3f}')"
done
