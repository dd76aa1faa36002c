#!/usr/bin/env bash
# Several training seeds' networks on a pipeline's table against that table's order-3+ render.
# With the figures training writes per channel, and whether any of those figures ranks the seeds as the render does
# (the question of choosing among seeds without rendering; issue 15). For PIPE_DIR (a `cargo xtask pipeline`
# output folder: its scene.json and table/), renders the table's order 3+ at 64^2 (512 frames, render seed 3), trains
# msnet-train's defaults plus FLAGS for each seed, renders the networks with the same render seed and prints the
# relative RMSE against the table's (all channels, as msnet-render's --compare-to, and per channel) beside each
# channel's validation L2 (held-out cells), validation ln-J loss, decoded-table L2 and energy L1 (weights.json);
# then, per channel, Kendall's tau between each figure and the render error over the seeds.
# Measured (commit a93d730, `cargo xtask pipeline --material lowfatmilk`, the L2 ln-J loss, seeds 1-6): render 0.0264
# / 0.0243 / 0.0326 / 0.0315 / 0.0277 / 0.0297; tau per channel R / G / B: validation L2 +0.20 / +0.47 / -0.47,
# validation ln-J -0.07 / +0.33 / -0.07, decoded-table L2 +0.33 / +0.20 / -0.47, energy L1 +0.47 / -0.20 / +0.20, pair
# RMS +0.33 / +0.33 / +0.47; seeds 7-12: 0.0302 / 0.0272 / 0.0335 / 0.0312 / 0.0320 / 0.0313, pair RMS tau -0.33 /
# -0.73 / +0.07: none ranks the seeds (docs/method.md). The default since, the Huber ln-J loss
# (msnet_train::FAR_HUBER), seeds 1-18: 0.0212 / 0.0279 / 0.0245 / 0.0324 / 0.0281 / 0.0222 / 0.0241 / 0.0252 / 0.0374
# / 0.0334 / 0.0262 / 0.0260 / 0.0310 / 0.0283 / 0.0288 / 0.0291 / 0.0226 / 0.0290 (mean 0.0276); FLAGS `--huber inf`
# gives the L2 loss's (mean 0.0303 over the same seeds). Commit e393b4a: each channel's render level (its sum over the
# table render's) against the half-space pairs' level per band of theta (pair_figure's eight bands): over seeds 1-18
# the levels are 1.0064 / 1.0007 / 0.9998 +- 0.0040 / 0.0041 / 0.0039 and follow the band of the scene's
# light-to-camera angle, 112-135 degrees (correlation +0.74 / +0.48 / +0.70; the neighbouring bands' correlations are
# negative, so the bands trade level among themselves). FLAGS `--pair-weight 2` (its own OUT_DIR): mean 0.0267, 15 of
# 18 within 3 %, paired -0.0009 +- 0.0012 against the default: not a change beyond the seeds' spread.
# Usage: docs/measurements/pipeline-seeds.sh PIPE_DIR [SEEDS] [OUT_DIR] [FLAGS...]   (defaults "1 2 3 4 5 6",
#        out/pipeline-seeds; lowfat milk: ~100 s of training and ~20 s of rendering per seed on 2 cores, after
#        `cargo build --release --workspace --bins --examples`; needs numpy and OpenEXR for Python). A run with other
#        FLAGS needs its own OUT_DIR.
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release
PIPE=$(cd "${1:?usage: pipeline-seeds.sh PIPE_DIR [SEEDS] [OUT_DIR] [FLAGS...]}" && pwd)
SEEDS=${2:-1 2 3 4 5 6}; OUT=${3:-$ROOT/out/pipeline-seeds}; shift $(( $# > 3 ? 3 : $# )); FLAGS=("$@")
mkdir -p "$OUT"; cd "$OUT"
python3 -c "
import json
s = json.load(open('$PIPE/scene.json')); s['camera']['width'] = s['camera']['height'] = 64
json.dump(s, open('scene64.json', 'w'))"
[ -f table3.json ] || $B/msnet-render --scene scene64.json --ms table --table "$PIPE/table" --orders 3+ --spp 512 \
  --seed 3 --out table3.exr > /dev/null 2>&1
for seed in $SEEDS; do
  w=w-$seed
  [ -f $w/weights.msnn ] || $B/msnet-train --table "$PIPE/table" --out $w --seed $seed "${FLAGS[@]}" > $w.log 2>&1
  $B/msnet-render --scene scene64.json --ms network --weights $w/weights.msnn --orders 3+ --spp 512 --seed 3 \
    --out net-$seed.exr --compare-to table3.exr > /dev/null 2>&1
done
# The held-out half-space pair figure of every seed's networks (msnet_train::pairs::pair_figures), per channel.
ws=(); for seed in $SEEDS; do ws+=(w-$seed/weights.msnn); done
$B/examples/pair_figure --table "$PIPE/table" "${ws[@]}" > pair-figures.txt
python3 - $SEEDS <<'PY'
import itertools, json, sys
import numpy as np
import OpenEXR
load = lambda p: OpenEXR.File(p).channels()['RGB'].pixels.astype(np.float64)
ref = load('table3.order3plus.exr')
seeds = sys.argv[1:]
figures = {'validation L2': 'validation-rel-l2-linear', 'validation ln-J': 'validation-loss-log',
           'decoded-table L2': 'table-rel-l2-linear', 'energy L1': 'table-energy-rel-l1'}
render, fig, level = [], {k: [] for k in figures}, []
for s in seeds:
    img = load(f'net-{s}.order3plus.exr')
    per = [np.sqrt(((img[..., c] - ref[..., c]) ** 2).mean()) / ref[..., c].mean() for c in range(3)]
    level.append([img[..., c].sum() / ref[..., c].sum() for c in range(3)])
    ch = json.load(open(f'w-{s}/weights.json'))['channels']
    total = json.load(open(f'net-{s}.json'))['rel-rmse-vs-compare']
    render.append(per)
    for k, key in figures.items():
        fig[k].append([c.get(key, float('nan')) for c in ch])
    print(f'seed {s}: render {total:.4f} (R / G / B {" / ".join(f"{v:.4f}" for v in per)}; level '
          + ' / '.join(f'{v:.4f}' for v in level[-1]) + '); '
          + '; '.join(f'{k} {" / ".join(f"{c[key]:.4f}" for c in ch)}' for k, key in figures.items()))
def tau(a, b):
    pairs = list(itertools.combinations(range(len(a)), 2))
    return sum(np.sign((a[i] - a[j]) * (b[i] - b[j])) for i, j in pairs) / max(len(pairs), 1)
# pair-figures.txt: 'w-SEED/weights.msnn channel C: pair rms X, level Y, by theta band L0 / L1 / ...'.
fig['pair RMS'] = [[0.0] * 3 for _ in seeds]
bands = [[None] * 3 for _ in seeds]
for line in open('pair-figures.txt'):
    name, rest = line.split(' channel ')
    c, rest = rest.split(': pair rms ')
    i = seeds.index(name.split('/')[0][2:])
    fig['pair RMS'][i][int(c)] = float(rest.split(',')[0])
    bands[i][int(c)] = [float(v) for v in rest.split('by theta band ')[1].split(' / ')]
print('pair RMS ' + '; '.join(f'seed {s} ' + ' / '.join(f'{v:.4f}' for v in f) for s, f in zip(seeds, fig['pair RMS'])))
for k in fig:
    print(f'Kendall tau, {k} against the render error, R / G / B: '
          + ' / '.join(f'{tau([r[c] for r in render], [f[c] for f in fig[k]]):+.2f}' for c in range(3)))
# The render's level per channel (its sum over the table render's) against the half-space pairs' level in each band
# of theta (the receiver's direction from the beam): which band's level a render's follows.
if len(seeds) > 2:
    for c in range(3):
        lv = np.array([l[c] for l in level])
        by = np.array([b[c] for b in bands])
        r = [np.corrcoef(lv, by[:, k])[0, 1] for k in range(by.shape[1])]
        print(f'channel {c}: render level {lv.mean():.4f} +- {lv.std(ddof=1):.4f} over the seeds; correlation with the '
              'half-space level by theta band (0 to pi): ' + ' / '.join(f'{v:+.2f}' for v in r))
PY
