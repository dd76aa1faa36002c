#!/usr/bin/env python3
"""Where the networks' order-3+ render error comes from, by distance from the source.

Decodes the networks onto a converged table's grid, then renders that table with the cells of one band of distance
r = sqrt(rho^2 + z^2) (cell centres, mfp) taken from the networks, and compares each render with the converged table's
own (relative RMSE, the renderer's figure). Also prints, per band, the relative L2 error (measure-weighted, G channel
and the others, receivers z > 0) of J and of the image model's pair difference D(a) = J(a) - J(T a),
T a = (rho, -z - 2 z_b, pi - theta, phi) at normal incidence, z_b = 0.7104 k mfp: the difference the render takes.

Usage: docs/measurements/band-attribution.py [FINE_TABLE] [WEIGHTS] [OUT_DIR]
  defaults out/table-floor/tfine, out/table-floor/w-1/weights.msnn, out/band-attribution; needs fine-reference.sh's
  renders (fixed-tfine-2048.exr and scene64.json beside FINE_TABLE) and target/release. Each render takes ~10 s.
Measured (recorded in commit dedaa62; the signed square-root networks of before the polar inputs, seed 1): rel. RMSE
by band within 1 mfp 0.011, 1-3 0.024, 3-10 0.069, 10-30 0.032, beyond 30 0.007, all 0.059; D's error (G) 1.6 / 2.3 /
3.5 / 5.0 / 5.4x J's in the same bands. The polar inputs with 40 000 steps of 256 (the near-regime defaults since;
table-floor.sh's w-1 trained with them): 0.005 / 0.010 / 0.025 / 0.025 / 0.006, all 0.037; D's error at 3-10 mfp 0.040
/ 0.047 / 0.046 against 0.091 / 0.070 / 0.079.
"""
import json
import os
import shutil
import subprocess
import sys

import numpy as np
from spliced_table import write_table

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))
BIN = os.path.join(ROOT, 'target', 'release')
fine = sys.argv[1] if len(sys.argv) > 1 else os.path.join(ROOT, 'out/table-floor/tfine')
weights = sys.argv[2] if len(sys.argv) > 2 else os.path.join(ROOT, 'out/table-floor/w-1/weights.msnn')
out = sys.argv[3] if len(sys.argv) > 3 else os.path.join(ROOT, 'out/band-attribution')
floor = os.path.dirname(os.path.abspath(fine))
reference = os.path.join(floor, 'fixed-tfine-2048.exr')
os.makedirs(out, exist_ok=True)
BANDS = [(0, 1), (1, 3), (3, 10), (10, 30), (30, 1e9), (0, 1e9)]

decoded = os.path.join(out, 'decoded')
if not os.path.exists(os.path.join(decoded, 'table.json')):
    subprocess.run([f'{BIN}/msnet-weights', 'decode', '--like', fine, '--out', decoded, weights], check=True,
                   stdout=subprocess.DEVNULL)
meta = json.load(open(os.path.join(fine, 'table.json')))
axes = meta['axes']
k = json.load(open(os.path.join(floor, 't40k-1', 'table.json')))['boundary-calibration']['k']
base = np.load(os.path.join(fine, 'table.npy'))
nets = np.load(os.path.join(decoded, 'table.npy'))


def geometry(c):
    ax = axes[c]
    rho, z, th, ph = (np.array(ax[n]) for n in ('rho', 'z', 'theta', 'phi'))
    rc, zc = 0.5 * (rho[1:] + rho[:-1]), 0.5 * (z[1:] + z[:-1])
    vol = np.pi * (rho[1:] ** 2 - rho[:-1] ** 2)[:, None] * np.diff(z)[None, :]
    solid = (np.cos(th[:-1]) - np.cos(th[1:]))[:, None] * np.diff(ph)[None, :] * 2
    return zc, vol[:, :, None, None] * solid[None, None], np.sqrt(rc[:, None] ** 2 + zc[None, :] ** 2)


def pair_difference(J, zc, z_b):
    flipped = J[:, :, ::-1, :]
    zq = -zc - 2 * z_b
    i = np.clip(np.searchsorted(zc, zq) - 1, 0, len(zc) - 2)
    f = np.clip((zq - zc[i]) / (zc[i + 1] - zc[i]), 0, 1)
    image = flipped[:, i] * (1 - f)[None, :, None, None] + flipped[:, i + 1] * f[None, :, None, None]
    image[:, (zq < zc[0]) | (zq > zc[-1])] = 0
    return J - image


print('band (mfp)   render rel. RMSE   J rel. L2   D rel. L2 (R / G / B)')
for lo, hi in BANDS:
    name = f'band-{lo:g}-{hi:g}'
    folder = os.path.join(out, name)
    hybrid = base.copy()
    errors = []
    for c in range(3):
        zc, m, r = geometry(c)
        inside = (r >= lo) & (r < hi)
        hybrid[c][inside] = nets[c][inside]
        J, N = base[c].astype(np.float64), nets[c].astype(np.float64)
        sel = np.broadcast_to((inside & (zc > 0)[None, :])[:, :, None, None], J.shape)
        dj = np.sqrt((m * (N - J) ** 2)[sel].sum() / (m * J ** 2)[sel].sum())
        D, DN = pair_difference(J, zc, 0.7104 * k[c]), pair_difference(N, zc, 0.7104 * k[c])
        dd = np.sqrt((m * (DN - D) ** 2)[sel].sum() / (m * D ** 2)[sel].sum())
        errors.append((dj, dd))
    write_table(folder, hybrid, fine)
    exr = os.path.join(out, name + '.exr')
    subprocess.run([f'{BIN}/msnet-render', '--scene', os.path.join(floor, 'scene64.json'), '--orders', '3+',
                    '--spp', '2048', '--ms-boundary', 'images', '--seed', '3', '--boundary-k',
                    ','.join('%.6f' % v for v in k), '--tilt-blend', '0,0,0', '--no-incidence-scale',
                    '--ms', 'table', '--table', folder, '--out', exr, '--compare-to', reference],
                   check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rmse = json.load(open(exr[:-4] + '.json'))['rel-rmse-vs-compare']
    print('%-12s %.4f             %s   %s' % (f'{lo:g}-{hi:g}', rmse,
                                             ' / '.join('%.3f' % e[0] for e in errors),
                                             ' / '.join('%.3f' % e[1] for e in errors)))
    shutil.rmtree(folder)
