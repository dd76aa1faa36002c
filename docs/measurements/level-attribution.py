#!/usr/bin/env python3
"""Which cells make two networks' order-3+ renders differ in level.

Decodes two weight files A and B onto their table's grid (`msnet-weights decode`), then renders, for one channel,
A's decoded table with the cells of one block of the grid taken from B's, and prints how far each block moves the
channel's level (the render's sum over the table render's sum) from A's: blocks of rho, z, theta and phi index, one
axis at a time (the other three whole), then the four axes' worst blocks together. The renders use the lowfat
protocol of docs/measurements/pipeline-seeds.sh (the table's scene at 64 x 64, 512 frames, render seed 3).

Usage: docs/measurements/level-attribution.py TABLE_DIR A.msnn B.msnn [CHANNEL] [OUT_DIR]
  e.g. the table/ of `cargo xtask pipeline --material lowfatmilk` with the seed-1 and seed-9 networks of
  pipeline-seeds.sh, channel 0 (R); OUT_DIR defaults to out/level-attribution. Needs target/release (msnet-render,
  msnet-weights) and numpy + OpenEXR. 35 renders, about 3 minutes on two cores.
Measured (recorded in commit e393b4a; the lowfat pipeline's table, seeds 1 and 9 with the Huber loss, R): the decoded
tables render 1.0044 and 1.0198 of the table's level. Of the +0.0153, rho index 4-8 (3.3-13 mfp) holds +0.0076; z
index 25-31 (0-12 mfp ahead of the source) +0.0089; theta index 10-12 (112-135 degrees from the beam, where the
scene's camera sees the lit spot, about 114 degrees from the light's direction) +0.0118; phi index 0-2 (0-45 degrees)
+0.0093. The four worst blocks together, 48 cells, hold +0.0024: the difference is spread over the theta band.
"""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import OpenEXR
from spliced_table import write_table

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
BIN = os.path.join(ROOT, 'target', 'release')
if len(sys.argv) < 4:
    sys.exit(__doc__)
table, wa, wb = sys.argv[1:4]
ch = int(sys.argv[4]) if len(sys.argv) > 4 else 0
out = sys.argv[5] if len(sys.argv) > 5 else os.path.join(ROOT, 'out/level-attribution')
os.makedirs(out, exist_ok=True)


def load(path):
    return OpenEXR.File(path).channels()['RGB'].pixels.astype(np.float64)


def render(ms_args, name):
    subprocess.run([f'{BIN}/msnet-render', '--scene', scene, *ms_args, '--orders', '3+', '--spp', '512', '--seed',
                    '3', '--out', os.path.join(out, name + '.exr')], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return load(os.path.join(out, name + '.order3plus.exr'))


scene = os.path.join(out, 'scene64.json')
s = json.load(open(os.path.join(os.path.dirname(os.path.abspath(table)), 'scene.json')))
s['camera']['width'] = s['camera']['height'] = 64
json.dump(s, open(scene, 'w'))
reference = render(['--ms', 'table', '--table', table], 'table')[..., ch].sum()
decoded = {}
for key, w in (('a', wa), ('b', wb)):
    d = os.path.join(out, 'decoded-' + key)
    if os.path.exists(d):
        shutil.rmtree(d)
    subprocess.run([f'{BIN}/msnet-weights', 'decode', '--like', table, '--out', d, w], check=True,
                   stdout=subprocess.DEVNULL)
    decoded[key] = np.load(os.path.join(d, 'table.npy'))
spliced = os.path.join(out, 'spliced')


def level(mask):
    """The channel's level with the cells of `mask` taken from B."""
    t = decoded['a'].copy()
    t[ch][mask] = decoded['b'][ch][mask]
    write_table(spliced, t, os.path.join(out, 'decoded-a'))
    return render(['--ms', 'table', '--table', spliced], 'spliced')[..., ch].sum() / reference


shape = decoded['a'].shape[1:]
base, full = level(np.zeros(shape, bool)), level(np.ones(shape, bool))
print(f'channel {ch}: A {base:.4f}, B {full:.4f} of the table\'s level; B - A {full - base:+.4f}')
worst = []
for axis, name in enumerate(['rho', 'z', 'theta', 'phi']):
    n = shape[axis]
    edges = sorted({round(n * f) for f in np.linspace(0, 1, min(n, 8) + 1)})
    moves = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = np.zeros(shape, bool)
        index = [slice(None)] * 4
        index[axis] = slice(lo, hi)
        m[tuple(index)] = True
        moves.append(((lo, hi), level(m) - base))
    print(f'  {name}: ' + ', '.join(f'[{lo}, {hi}) {d:+.4f}' for (lo, hi), d in moves))
    worst.append(max(moves, key=lambda x: abs(x[1]))[0])
m = np.zeros(shape, bool)
m[tuple(slice(lo, hi) for lo, hi in worst)] = True
print(f'  the four worst blocks together ({m.sum()} cells): {level(m) - base:+.4f}')
