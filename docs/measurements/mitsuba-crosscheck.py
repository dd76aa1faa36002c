#!/usr/bin/env python3
"""Whether our path tracer agrees with Mitsuba 3's volumetric path tracer on a scene (a mesh boundary included).

A JSON scene is written as Mitsuba 3 XML by `msnet-render --export-mitsuba` (at SIZE x SIZE); a Mitsuba XML scene
is read as it is by both renderers. Mitsuba loads the XML (`mi.load_file`) and renders it twice with the
`scalar_rgb` variant (two seeds, SPP samples per pixel each); ours renders the scene twice (`msnet-render --method
pt`, seeds 1 and 2, the same samples). It prints per channel the mean ratio Mitsuba / ours with its standard
error, and the
relative RMSE between the two renderers' converged images without the renders' noise (the mean over pixels of
(A1 - B1)(A2 - B2): the two pairs' noises are independent), beside each renderer's own noise.

Setup (Mitsuba 3 from the Python registry; scalar_rgb needs no LLVM):
    python3 -m venv V && V/bin/pip install mitsuba numpy OpenEXR
Usage (after cargo build --release):
    V/bin/python3 docs/measurements/mitsuba-crosscheck.py fixtures/scenes/torus.json [SIZE] [SPP] [OUT_DIR]
    V/bin/python3 docs/measurements/mitsuba-crosscheck.py --load-all [OUT_DIR]
(the second exports every fixture scene and has Mitsuba load each, printing the plugins it made)
(defaults 64, 1024, out/mitsuba-crosscheck; SIZE applies to JSON scenes, an XML scene keeps its film's size).
"""
import json
import math
import os
import subprocess
import sys

import mitsuba as mi
import numpy as np
import OpenEXR

mi.set_variant('scalar_rgb')

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), '..', '..'))


def load_exr(path):
    return OpenEXR.File(path).channels()['RGB'].pixels.astype(np.float64)


def load_all(out):
    """Export every fixture scene and load each export in Mitsuba."""
    render = os.path.join(ROOT, 'target', 'release', 'msnet-render')
    fixtures = os.path.join(ROOT, 'fixtures', 'scenes')
    os.makedirs(out, exist_ok=True)
    failed = 0
    for name in sorted(os.listdir(fixtures)):
        if not name.endswith('.json'):
            continue
        xml = os.path.join(out, name[:-5] + '.xml')
        subprocess.run([render, '--scene', os.path.join(fixtures, name), '--export-mitsuba', xml], check=True,
                       stdout=subprocess.DEVNULL)
        try:
            scene = mi.load_file(xml)
            print(f'{name}: loaded, {len(scene.shapes())} shapes, {len(scene.emitters())} emitters')
        except Exception as e:  # Mitsuba raises its own exception types
            failed += 1
            print(f'{name}: FAILED: {e}')
    print(f'{failed} failed')
    sys.exit(1 if failed else 0)


def main():
    if sys.argv[1] == '--load-all':
        load_all(sys.argv[2] if len(sys.argv) > 2 else os.path.join(ROOT, 'out', 'mitsuba-load-all'))
    scene_path = os.path.abspath(sys.argv[1])
    size = int(sys.argv[2]) if len(sys.argv) > 2 else 64
    spp = int(sys.argv[3]) if len(sys.argv) > 3 else 1024
    out = sys.argv[4] if len(sys.argv) > 4 else os.path.join(ROOT, 'out', 'mitsuba-crosscheck')
    os.makedirs(out, exist_ok=True)
    render = os.path.join(ROOT, 'target', 'release', 'msnet-render')
    if scene_path.endswith('.xml'):
        ours_scene = xml = scene_path
    else:
        scene = json.load(open(scene_path))
        scene['camera']['width'] = scene['camera']['height'] = size
        ours_scene = os.path.join(out, 'scene.json')
        if scene['medium']['boundary']['shape'] == 'mesh':
            scene['medium']['boundary']['file'] = os.path.join(os.path.dirname(scene_path),
                                                               scene['medium']['boundary']['file'])
        json.dump(scene, open(ours_scene, 'w'))
        xml = os.path.join(out, 'scene.xml')
        subprocess.run([render, '--scene', ours_scene, '--export-mitsuba', xml, '--spp', str(spp)], check=True,
                       stdout=subprocess.DEVNULL)
    mitsuba = mi.load_file(xml)
    size = mitsuba.sensors()[0].film().size()
    ours, theirs = [], []
    for seed in (1, 2):
        exr = os.path.join(out, f'ours-{seed}.exr')
        subprocess.run([render, '--scene', ours_scene,
                        '--method', 'pt', '--spp', str(spp), '--seed', str(seed), '--out', exr],
                       check=True, stdout=subprocess.DEVNULL)
        ours.append(load_exr(exr))
        image = mi.render(mitsuba, seed=seed, spp=spp)
        theirs.append(np.array(image, dtype=np.float64)[..., :3])
        mi.util.write_bitmap(os.path.join(out, f'mitsuba-{seed}.exr'), image)
    a, b = np.mean(ours, axis=0), np.mean(theirs, axis=0)
    pixels = a.shape[0] * a.shape[1]
    print(f'{os.path.basename(scene_path)} at {size[0]}x{size[1]}, {spp} samples per pixel per render, two renders each')
    print('| channel | ours | Mitsuba | Mitsuba / ours | standard error |')
    print('|---|---|---|---|---|')
    for c, name in enumerate('RGB'):
        ma, mb = a[..., c].mean(), b[..., c].mean()
        # Pixel noise is independent across pixels: the mean's variance from the two renders' difference.
        va = ((ours[0][..., c] - ours[1][..., c]) ** 2).mean() / 2 / pixels / 2
        vb = ((theirs[0][..., c] - theirs[1][..., c]) ** 2).mean() / 2 / pixels / 2
        ratio = mb / ma
        se = ratio * math.sqrt(va / ma ** 2 + vb / mb ** 2)
        print(f'| {name} | {ma:.5f} | {mb:.5f} | {ratio:.4f} | {se:.4f} |')
    products = (ours[0] - theirs[0]) * (ours[1] - theirs[1])
    cross = products.mean()
    cross_se = products.std() / math.sqrt(products.size)
    mean = a.mean()
    noise = lambda r: math.sqrt(((r[0] - r[1]) ** 2).mean() / 2) / mean
    print(f'relative RMSE between the converged images (noise-free): {math.sqrt(max(cross, 0.0)) / mean:.4f} '
          f'(cross term {cross / mean ** 2:+.2e} +- {cross_se / mean ** 2:.1e}); each render\'s own noise: ours {noise(ours):.4f}, '
          f'Mitsuba {noise(theirs):.4f}')
    flipped = ((ours[0] - theirs[0][:, ::-1]) * (ours[1] - theirs[1][:, ::-1])).mean()
    print(f'(the same against Mitsuba mirrored left-right: {math.sqrt(max(flipped, 0.0)) / mean:.4f}, '
          'a check of the camera\'s handedness)')


if __name__ == '__main__':
    main()
