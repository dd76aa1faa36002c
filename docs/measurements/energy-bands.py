#!/usr/bin/env python3
"""Where a table's energy lies and how much of it the networks keep (issue 15; numpy only).

Usage: docs/measurements/energy-bands.py TABLE_DIR OTHER [OTHER ...]
(after `cargo build --release`: each OTHER that is a weight file is decoded onto TABLE_DIR's grid by
`msnet-weights decode`; an OTHER that is a table folder of the same grid is compared as it is, for the tables' own
noise in the same figures).

Per channel: the decoded table's linear rel. L2 (measure x J^2-weighted, weights.json's table-rel-l2-linear), its
energy rel. L1 (sum m |dJ| / sum m J, table-energy-rel-l1), the energy ratio networks / table, and per band of the
distance from the source (mfp, cell centres) the band's share of the table's energy (measure x J), the networks'
energy over the table's there and the band's energy L1 (sum m |dJ| / sum m J over the band). Measured (recorded in
commit 376bb0c) on the lowfat sphere's scene table (docs/measurements/lowfat.sh's out/lowfat): networks with the far
regime's energy draws (seed 1) 0.98-1.07 of the table in every band; without them (--energy 0) R 1.23 at 30-100 mfp
and 0.38 beyond 100 mfp, where 94 % of R's energy is (energy ratio 0.77). Whole milk's pipeline-size table: energy
ratio 0.988-1.012 without energy draws. Measured (recorded in commit 0f048ae) on whole milk's pipeline-size table
(table-floor.sh's t40k-1) against its networks (w-1) and a 400 000-photon table (t400k-3), band L1 (channels' range):
within 1 mfp 4.3-5.5 % against 2.9-3.3 %, 1-10 mfp 1.4-2.2 % against 0.9-1.4 %, 10-30 mfp 1.6-4.9 % against 1.0-1.2 %,
30-100 mfp 9.1-18.5 % against 1.5-2.6 %.
"""
import json, os, subprocess, sys, tempfile

import numpy as np

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), '..', '..')
BANDS = [(0, 1), (1, 3), (3, 10), (10, 30), (30, 100), (100, float('inf'))]


def measures(axes):
    r, z, th, ph = (np.array(axes[k]) for k in ('rho', 'z', 'theta', 'phi'))
    m = (np.pi * (r[1:] ** 2 - r[:-1] ** 2))[:, None, None, None] * np.diff(z)[None, :, None, None] \
        * (np.cos(th[:-1]) - np.cos(th[1:]))[None, None, :, None] * np.diff(ph)[None, None, None, :]
    rc, zc = 0.5 * (r[1:] + r[:-1]), 0.5 * (z[1:] + z[:-1])
    return m, np.sqrt(rc[:, None] ** 2 + zc[None, :] ** 2)[:, :, None, None]


def main():
    table_dir, weights = sys.argv[1], sys.argv[2:]
    meta = json.load(open(os.path.join(table_dir, 'table.json')))
    table = np.load(os.path.join(table_dir, 'table.npy'))
    for w in weights:
        if os.path.isdir(w):
            decoded = np.load(os.path.join(w, 'table.npy'))
        else:
            with tempfile.TemporaryDirectory() as out:
                subprocess.run([os.path.join(ROOT, 'target', 'release', 'msnet-weights'), 'decode', w, '--like',
                                table_dir, '--out', out], check=True, capture_output=True)
                decoded = np.load(os.path.join(out, 'table.npy'))
        if decoded.shape != table.shape:
            sys.exit(f'{w}: shape {decoded.shape}, the table {table.shape}')
        print(w)
        for c in range(3):
            m, dist = measures(meta['axes'][c])
            j, d = table[c].astype(np.float64), decoded[c].astype(np.float64)
            energy = (m * j).sum()
            l2 = np.sqrt((m * (d - j) ** 2).sum() / (m * j * j).sum())
            l1 = (m * np.abs(d - j)).sum() / energy
            bands = []
            for lo, hi in BANDS:
                sel = (dist >= lo) & (dist < hi)
                share = (m * j * sel).sum()
                ratio = (m * d * sel).sum() / share if share > 0 else float('nan')
                band_l1 = (m * np.abs(d - j) * sel).sum() / share if share > 0 else float('nan')
                bands.append(f'{lo}-{hi:g} mfp: share {share / energy:.3f}, ratio {ratio:.3f}, L1 {100 * band_l1:.1f} %')
            print(f"  {'RGB'[c]}: L2 {100 * l2:.1f} %, energy L1 {100 * l1:.1f} %, energy ratio "
                  f"{(m * d).sum() / energy:.3f} | " + '; '.join(bands))


if __name__ == '__main__':
    main()
