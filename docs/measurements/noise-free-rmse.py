#!/usr/bin/env python3
"""A relative RMSE between two renders without their noise, from two render seeds.

From two independent render seeds A and B (each pair rendered with the same seed), E_s = IMAGE_s - REFERENCE_s. The
noises of E_A and E_B are independent, so mean(E_A E_B) estimates the squared difference of the converged images, and
sqrt(mean(E_A E_B)) / mean(REFERENCE) is the relative RMSE without the noise (msnet-render's --compare-to figure keeps
it); the rest, in quadrature, is the noise. Needs numpy and the OpenEXR package.

Usage: docs/measurements/noise-free-rmse.py REF_A.exr REF_B.exr IMAGE_A.exr IMAGE_B.exr
Measured (commit a93d730, lowfat milk's pipeline table, order 3+ at 64^2, 512 frames, render seeds 3 and 4, the
networks of training seeds 1 and 3): 0.0264 / 0.0258 -> 0.0242 without the noise, and 0.0326 / 0.0318 -> 0.0307;
the noise part 0.0097 in both.
"""
import sys

import numpy as np
import OpenEXR


def load(path):
    return OpenEXR.File(path).channels()['RGB'].pixels.astype(np.float64)


def main():
    ref_a, ref_b, img_a, img_b = map(load, sys.argv[1:5])
    e_a, e_b = img_a - ref_a, img_b - ref_b
    mean = 0.5 * (ref_a + ref_b)
    cross = (e_a * e_b).mean()
    per_channel = ' / '.join(f'{np.sqrt(max((e_a[..., c] * e_b[..., c]).mean(), 0.0)) / mean[..., c].mean():.4f}'
                             for c in range(3))
    noise = np.sqrt(max(0.5 * ((e_a ** 2).mean() + (e_b ** 2).mean()) - cross, 0.0)) / mean.mean()
    print(f'rel. RMSE seed A {np.sqrt((e_a ** 2).mean()) / ref_a.mean():.4f}, seed B '
          f'{np.sqrt((e_b ** 2).mean()) / ref_b.mean():.4f}; without the noise {np.sqrt(max(cross, 0.0)) / mean.mean():.4f} '
          f'(R / G / B {per_channel}); the noise {noise:.4f}')


if __name__ == '__main__':
    main()
