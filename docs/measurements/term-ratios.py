#!/usr/bin/env python3
"""One term of a render against the reference's image of it, with both standard errors, on the medium and the floor.

Per channel the ratio of the sums and each image's relative standard error of that sum (from the .var.exr beside each
term image), then split into the medium's pixels (where the reference's order 1 is nonzero) and the rest (the floor),
and the rest by bands of 8 rows. Tells a bias from noise where msnet-render's region ratios (interior / silhouette) do
not reach: the floor. Needs numpy and the OpenEXR package (`pip install OpenEXR`).

Usage: docs/measurements/term-ratios.py REFERENCE_PREFIX RENDER_PREFIX TERM
(prefixes without .exr: e.g. out/pipeline/renders/reference and a render written with --out FAST.exr, TERM one of
surface, order1, order2, order3plus, indirect).
Measured (commit 0cdcd60), the default scene's indirect term (`msnet-render --scene out/pipeline/scene.json --orders
indirect --ms table --table out/pipeline/table --spp 1000000000 --time-budget 60 --seed 11 --out /tmp/ind-whole.exr`):
0.977 / 0.977 / 0.977 with relative standard errors of 0.03-0.04 %; the sphere's pixels 0.990 (77 % of the term), the
floor's 0.933, 0.886 in the rows next to the contact. Lowfat milk's order 2 (`--orders 2 --ms none`, 60 s): 1.001 /
0.996 / 0.995 over the image, the 150-s reference's relative standard errors 2.1 / 1.6 / 1.2 %.
"""
import sys

import numpy as np
import OpenEXR


def load(path):
    return np.asarray(OpenEXR.File(path).channels()['RGB'].pixels, dtype=np.float64)


def main():
    ref_prefix, render_prefix, term = sys.argv[1:4]
    ref, ref_var = load(f'{ref_prefix}.{term}.exr'), load(f'{ref_prefix}.{term}.var.exr')
    img, img_var = load(f'{render_prefix}.{term}.exr'), load(f'{render_prefix}.{term}.var.exr')
    if ref.shape != img.shape:
        sys.exit(f'{render_prefix}.{term}.exr: shape {img.shape}, the reference {ref.shape}')
    for c in range(3):
        s = ref[..., c].sum()
        if s <= 0:
            print(f"{'RGB'[c]}: the reference has none of {term}")
            continue
        print(f"{'RGB'[c]}: render / reference {img[..., c].sum() / s:.4f}, relative standard error reference "
              f"{np.sqrt(ref_var[..., c].sum()) / s:.4f}, render {np.sqrt(img_var[..., c].sum()) / img[..., c].sum():.4f}")
    r, f = ref.mean(axis=2), img.mean(axis=2)
    medium = load(f'{ref_prefix}.order1.exr').mean(axis=2) > 0
    total = r.sum()
    for name, sel in [('medium', medium), ('rest (floor)', ~medium & (r > 0))]:
        if r[sel].sum() > 0:
            print(f'{name}: {sel.sum()} pixels, {r[sel].sum() / total:.3f} of the term, '
                  f'render / reference {f[sel].sum() / r[sel].sum():.4f}')
    rest = ~medium & (r > 0)
    for r0 in range(0, r.shape[0], 8):
        band = rest.copy()
        band[:r0] = False
        band[r0 + 8:] = False
        if r[band].sum() > 0:
            print(f'  rows {r0}-{r0 + 7}: {r[band].sum() / total:.3f} of the term, '
                  f'render / reference {f[band].sum() / r[band].sum():.4f}')


if __name__ == '__main__':
    main()
