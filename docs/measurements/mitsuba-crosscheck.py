#!/usr/bin/env python3
"""Whether our path tracer agrees with Mitsuba 3's volumetric path tracer on a scene (a mesh boundary included).

Builds the Mitsuba scene from our scene JSON (an index-matched boundary as a `null` BSDF, a dielectric one as
Mitsuba's smooth `dielectric`, around a homogeneous medium with
sigma_t and albedo per channel and an isotropic or HG phase; point lights, sphere and quad area lights (black
shapes with an area emitter) and a constant environment; square diffuse planes as rectangles; the
pinhole camera with its vertical field of view and a box pixel filter), renders it twice with the `scalar_rgb`
variant's `volpath` (two seeds, SPP samples per pixel each), renders ours twice (`msnet-render --method pt`, seeds 1
and 2, the same samples), and prints per channel the mean ratio Mitsuba / ours with its standard error, and the
relative RMSE between the two renderers' converged images without the renders' noise (the mean over pixels of
(A1 - B1)(A2 - B2): the two pairs' noises are independent), beside each renderer's own noise.

Setup (Mitsuba 3 from the Python registry; scalar_rgb needs no LLVM):
    python3 -m venv V && V/bin/pip install mitsuba numpy OpenEXR
Usage (after cargo build --release):
    V/bin/python3 docs/measurements/mitsuba-crosscheck.py fixtures/scenes/torus.json [SIZE] [SPP] [OUT_DIR]
(defaults 64, 1024, out/mitsuba-crosscheck).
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


def mitsuba_scene(scene, scene_dir, size, spp, seed):
    cam = scene['camera']
    med = scene['medium']
    if 'material' in med:
        raise SystemExit('a preset material: give the scene sigma_s / sigma_a per scene unit for this check')
    sigma_s, sigma_a = np.array(med['sigma_s']), np.array(med['sigma_a'])
    sigma_t = sigma_s + sigma_a
    albedo = np.where(sigma_t > 0, sigma_s / np.where(sigma_t > 0, sigma_t, 1), 0)
    g = med.get('g', 0.0)
    if isinstance(g, list):
        if max(g) != min(g):
            raise SystemExit('g per channel: Mitsuba\'s hg phase takes one g')
        g = g[0]
    phase = {'type': 'isotropic'} if g == 0 else {'type': 'hg', 'g': g}
    # An RGB value is a reflectance in [0, 1] to Mitsuba: sigma_t goes in as its shape times `scale`.
    top = float(sigma_t.max())
    medium = {'type': 'homogeneous', 'sigma_t': {'type': 'rgb', 'value': (sigma_t / top).tolist()},
              'albedo': {'type': 'rgb', 'value': albedo.tolist()}, 'scale': top, 'phase': phase}
    b = med['boundary']
    if b['shape'] == 'sphere':
        shape = {'type': 'sphere', 'center': b['center'], 'radius': b['radius']}
    elif b['shape'] == 'box':
        lo, hi = np.array(b['min']), np.array(b['max'])
        shape = {'type': 'cube', 'to_world': mi.ScalarTransform4f().translate((lo + hi) / 2).scale((hi - lo) / 2)}
    else:
        scale, translate = b.get('scale', 1.0), b.get('translate', [0, 0, 0])
        shape = {'type': b['file'].rsplit('.', 1)[-1], 'filename': os.path.join(scene_dir, b['file']),
                 'face_normals': True,
                 'to_world': mi.ScalarTransform4f().translate(translate).scale(scale)}
    interface = med.get('interface', 'index_matched')
    if isinstance(interface, dict) and interface.get('dielectric', 1.0) != 1.0:
        shape['bsdf'] = {'type': 'dielectric', 'int_ior': float(interface['dielectric']), 'ext_ior': 1.0}
    else:
        shape['bsdf'] = {'type': 'null'}
    shape['interior'] = medium
    d = {'type': 'scene',
         'integrator': {'type': 'volpath', 'max_depth': -1},
         'sensor': {'type': 'perspective', 'fov': cam['fov_y_deg'], 'fov_axis': 'y',
                    'to_world': mi.ScalarTransform4f().look_at(origin=cam['origin'], target=cam['target'],
                                                               up=cam['up']),
                    'sampler': {'type': 'independent', 'sample_count': spp, 'seed': seed},
                    'film': {'type': 'hdrfilm', 'width': size, 'height': size, 'rfilter': {'type': 'box'},
                             'pixel_format': 'rgb'}},
         'medium_shape': shape}
    black = {'type': 'diffuse', 'reflectance': {'type': 'rgb', 'value': [0, 0, 0]}}
    for i, light in enumerate(scene.get('lights', [])):
        kind = light['type']
        if kind == 'point':
            d[f'light{i}'] = {'type': 'point', 'position': light['position'],
                              'intensity': {'type': 'rgb', 'value': light['intensity']}}
        elif kind == 'sphere':
            # Ours are opaque and black apart from their emission.
            d[f'light{i}'] = {'type': 'sphere', 'center': light['center'], 'radius': light['radius'],
                              'bsdf': black,
                              'emitter': {'type': 'area', 'radiance': {'type': 'rgb', 'value': light['radiance']}}}
        elif kind == 'quad':
            # Mitsuba's rectangle [-1, 1]^2 in z = 0 emits toward +z: map it onto corner + a u + b v.
            u, v = np.array(light['edge_u'], dtype=float), np.array(light['edge_v'], dtype=float)
            n = np.cross(u, v)
            n /= np.linalg.norm(n)
            centre = np.array(light['corner'], dtype=float) + (u + v) / 2
            m = np.identity(4)
            m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = u / 2, v / 2, n, centre
            d[f'light{i}'] = {'type': 'rectangle', 'to_world': mi.ScalarTransform4f(m.tolist()), 'bsdf': black,
                              'emitter': {'type': 'area', 'radiance': {'type': 'rgb', 'value': light['radiance']}}}
        elif kind == 'environment':
            d[f'light{i}'] = {'type': 'constant', 'radiance': {'type': 'rgb', 'value': light['radiance']}}
        else:
            raise SystemExit(f"light {i}: {kind} lights are not in this check")
    for i, s in enumerate(scene.get('surfaces', [])):
        n = np.array(s['normal'], dtype=float)
        n /= np.linalg.norm(n)
        # Mitsuba's rectangle is [-1, 1]^2 in z = 0 facing +z: rotate +z onto the normal.
        axis = np.cross([0, 0, 1], n)
        angle = math.degrees(math.acos(max(-1.0, min(1.0, n[2]))))
        to_world = mi.ScalarTransform4f().translate(s['point'])
        if np.linalg.norm(axis) > 1e-12:
            to_world = to_world.rotate(axis / np.linalg.norm(axis), angle)
        elif n[2] < 0:
            to_world = to_world.rotate([1, 0, 0], 180)
        to_world = to_world.scale([s['size'] / 2, s['size'] / 2, 1])
        d[f'plane{i}'] = {'type': 'rectangle', 'to_world': to_world,
                          'bsdf': {'type': 'diffuse', 'reflectance': {'type': 'rgb', 'value': s['albedo']}}}
    return mi.load_dict(d)


def load_exr(path):
    return OpenEXR.File(path).channels()['RGB'].pixels.astype(np.float64)


def main():
    scene_path = os.path.abspath(sys.argv[1])
    size = int(sys.argv[2]) if len(sys.argv) > 2 else 64
    spp = int(sys.argv[3]) if len(sys.argv) > 3 else 1024
    out = sys.argv[4] if len(sys.argv) > 4 else os.path.join(ROOT, 'out', 'mitsuba-crosscheck')
    os.makedirs(out, exist_ok=True)
    scene = json.load(open(scene_path))
    scene['camera']['width'] = scene['camera']['height'] = size
    ours_scene = os.path.join(out, 'scene.json')
    if scene['medium']['boundary']['shape'] == 'mesh':
        scene['medium']['boundary']['file'] = os.path.join(os.path.dirname(scene_path),
                                                           scene['medium']['boundary']['file'])
    json.dump(scene, open(ours_scene, 'w'))
    ours, theirs = [], []
    for seed in (1, 2):
        exr = os.path.join(out, f'ours-{seed}.exr')
        subprocess.run([os.path.join(ROOT, 'target', 'release', 'msnet-render'), '--scene', ours_scene,
                        '--method', 'pt', '--spp', str(spp), '--seed', str(seed), '--out', exr],
                       check=True, stdout=subprocess.DEVNULL)
        ours.append(load_exr(exr))
        image = mi.render(mitsuba_scene(scene, os.path.dirname(scene_path), size, spp, seed), seed=seed)
        theirs.append(np.array(image, dtype=np.float64)[..., :3])
        mi.util.write_bitmap(os.path.join(out, f'mitsuba-{seed}.exr'), image)
    a, b = np.mean(ours, axis=0), np.mean(theirs, axis=0)
    pixels = a.shape[0] * a.shape[1]
    print(f'{os.path.basename(scene_path)} at {size}x{size}, {spp} samples per pixel per render, two renders each')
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
    cross = ((ours[0] - theirs[0]) * (ours[1] - theirs[1])).mean()
    mean = a.mean()
    noise = lambda r: math.sqrt(((r[0] - r[1]) ** 2).mean() / 2) / mean
    print(f'relative RMSE between the converged images (noise-free): {math.sqrt(max(cross, 0.0)) / mean:.4f} '
          f'(cross term {cross / mean ** 2:+.2e}); each render\'s own noise: ours {noise(ours):.4f}, '
          f'Mitsuba {noise(theirs):.4f}')
    flipped = ((ours[0] - theirs[0][:, ::-1]) * (ours[1] - theirs[1][:, ::-1])).mean()
    print(f'(the same against Mitsuba mirrored left-right: {math.sqrt(max(flipped, 0.0)) / mean:.4f}, '
          'a check of the camera\'s handedness)')


if __name__ == '__main__':
    main()
