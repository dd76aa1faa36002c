#!/usr/bin/env bash
# How far the full table's own order-3+ render is from the truth, next to the networks'.
# (Issue 15: "the networks' order-3+ render within 3 % of the full table's".) The thick sphere in whole milk, its
# table as the pipeline builds it (32x50x16x8, 40 000 photons) with precompute seeds 1 and 2, and two tables of ten
# times the photons (seeds 3, 4) as the reference; networks trained on table 1 (msnet-train's defaults, training seeds
# 1-3). Every render is order 3+ with the image model, 64^2, FRAMES frames, render seed 3 (the same sampling in every
# render), so the pairs differ by their fields only; each line is one pair's relative RMSE (image.rs's: RMS difference
# over the reference's mean) and the order-3+ mean per channel.
# Measured (commit 747c4db, FRAMES=2048; 8192 moved no pair by more than 0.001, 512 by under 0.003): the 400
# 000-photon tables against each other 0.016; table 1 against table 2 0.049; tables 1 / 2 against the 400 000-photon
# table 0.059 / 0.065; the networks (training seeds 1 / 2 / 3) against table 1 0.068 / 0.068 / 0.056, against the 400
# 000-photon table 0.059 / 0.074 / 0.069 (polar inputs and 40 000 steps of 256, commit dedaa62: 0.044 / 0.045 / 0.033
# and 0.057 / 0.056 / 0.055). A full table of the pipeline's size is itself about 0.06 from the truth (sqrt(0.059^2 -
# 0.016^2 / 2) = 0.058), and the networks are about as far: a 3 % match to the full table would mean matching its
# noise. The same training on the 400 000-photon table t400k-3 ("net400", commit b95eee7): 0.042 / 0.033 / 0.035 from
# it, 0.034 / 0.028 / 0.032 from t400k-4 (decoded-table L2 0.8-1.3 %).
# Usage: docs/measurements/table-floor.sh [FRAMES] [OUT_DIR]   (defaults 2048, out/table-floor; about 6 minutes on 2
#        cores after `cargo build --release`: the two large tables take 50 s each, each render 8 s at 2048 frames)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release; S=$ROOT/fixtures/scenes
FRAMES=${1:-2048}; OUT=${2:-$ROOT/out/table-floor}; mkdir -p "$OUT"; cd "$OUT"
python3 -c "
import json
s = json.load(open('$S/thick-sphere.json')); s['camera']['width'] = s['camera']['height'] = 64
json.dump(s, open('scene64.json', 'w'))"
for spec in "t40k-1 40000 1" "t40k-2 40000 2" "t400k-3 400000 3" "t400k-4 400000 4"; do
  set -- $spec
  [ -f $1/table.json ] || $B/msnet-precompute --scene $S/thick-sphere.json --out $1 --grid 32x50x16x8 \
    --photons $2 --seed $3 > $1.log 2>&1
done
for seed in 1 2 3; do
  [ -f w-$seed/weights.msnn ] || $B/msnet-train --table t40k-1 --out w-$seed --seed $seed > w-$seed.log 2>&1
  # The same training on a reference table: the networks' own error, with the table's noise taken away.
  [ -f w400-$seed/weights.msnn ] || $B/msnet-train --table t400k-3 --out w400-$seed --seed $seed > w400-$seed.log 2>&1
done
R=(--scene scene64.json --orders 3+ --spp "$FRAMES" --ms-boundary images --seed 3)
source_of() {
  case $1 in
    net400-*) echo "--ms network --weights w400-${1#net400-}/weights.msnn";;
    net-*) echo "--ms network --weights w-${1#net-}/weights.msnn";;
    *) echo "--ms table --table $1";;
  esac
}
for t in t400k-3 t400k-4 t40k-1; do
  [ -f $t-$FRAMES.json ] || $B/msnet-render "${R[@]}" $(source_of $t) --out $t-$FRAMES.exr > /dev/null 2>&1
done
# One render of A compared with B's (the renders are deterministic: the same seed gives the same image).
pair() { # A B WHAT
  local out=$1-vs-$2-$FRAMES
  [ -f $out.json ] || $B/msnet-render "${R[@]}" $(source_of $1) --out $out.exr --compare-to $2-$FRAMES.exr \
    > /dev/null 2>&1
  python3 -c "
import json
m = json.load(open('$out.json'))
print('$1 vs $2: rel. RMSE %.4f  ($3; order-3+ mean %s)' % (m['rel-rmse-vs-compare'],
      ' / '.join('%.5f' % v for v in m['terms']['order3plus']['mean-rgb'])))"
}
pair t400k-4 t400k-3 "the reference tables against each other"
pair t40k-2 t40k-1 "the full table, another precompute seed"
pair t40k-1 t400k-3 "the full table against the reference"
pair t40k-2 t400k-3 "the other full table against the reference"
for seed in 1 2 3; do
  pair net-$seed t40k-1 "networks, training seed $seed, against their full table"
  pair net-$seed t400k-3 "networks, training seed $seed, against the reference"
done
for seed in 1 2 3; do
  pair net400-$seed t400k-3 "networks trained on the reference table, seed $seed, against it"
  pair net400-$seed t400k-4 "networks trained on the reference table, seed $seed, against the other"
done
