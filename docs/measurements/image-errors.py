#!/usr/bin/env python3
"""Where two renders differ: per channel, and by the reference's brightness.

Per channel relative RMSE, the squared error by brightness decile of the reference, and the brightest pixels
(issue 15's lowfat analysis). Needs numpy and the OpenEXR package (`pip install OpenEXR`).

Usage: docs/measurements/image-errors.py REFERENCE.exr IMAGE.exr [IMAGE.exr ...]
(e.g. the order-3+ images of docs/measurements/lowfat.sh with RENDER=1: table3.order3plus.exr and
net-SEED.order3plus.exr). Relative RMSE as msnet-render's: RMS of the difference over the reference's mean.
Measured (recorded in commit 376bb0c) on the lowfat sphere's scene table, networks of training seeds 1 / 2 / 3 with
the far regime's defaults: per channel R 0.376 / 0.237 / 0.244, G 0.184 / 0.198 / 0.193, B 0.134 / 0.164 / 0.189; 94 %
of seed 1's squared error in the brightest 10 % of pixels (the lit spot), where the networks are 0.97 of the table
(channel mean).
"""
import sys

import numpy as np
import OpenEXR


def load(path):
    return OpenEXR.File(path).channels()['RGB'].pixels.astype(np.float64)


def main():
    ref = load(sys.argv[1])
    lum = ref.mean(axis=2).ravel()
    order = np.argsort(-lum)
    n = len(order)
    for path in sys.argv[2:]:
        img = load(path)
        per_channel = ' / '.join(f'{np.sqrt(((img[..., c] - ref[..., c]) ** 2).mean()) / ref[..., c].mean():.3f}'
                                 for c in range(3))
        total = np.sqrt(((img - ref) ** 2).mean()) / ref.mean()
        print(f'{path}: rel. RMSE {total:.4f}, per channel R / G / B {per_channel}')
        err = ((img - ref) ** 2).mean(axis=2).ravel()
        mean = img.mean(axis=2).ravel()
        for q in (0.01, 0.03, 0.1, 0.3):
            sel = order[:max(1, int(q * n))]
            print(f'  brightest {100 * q:.0f} % of pixels: {err[sel].sum() / err.sum():.2f} of the squared error, '
                  f'image / reference {mean[sel].sum() / lum[sel].sum():.3f}')
        i = order[0]
        print(f'  brightest pixel {divmod(int(i), ref.shape[1])}: reference {ref.reshape(-1, 3)[i].round(4)}, '
              f'image {img.reshape(-1, 3)[i].round(4)}')


if __name__ == '__main__':
    main()
