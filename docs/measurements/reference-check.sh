#!/usr/bin/env bash
# Whether a pipeline report's noise-free errors hold with other references: two more, independently seeded.
# Renders two more path-traced references of the pipeline's scene with the same frames as its own (seeds 2999,
# 3999), then for every row of report.json recomputes the noise-free relative RMSE of that row's image against
# the new pair (DESIGN.md §7, the estimate msnet_render::image::noise_free_rmse makes) and prints both.
# Needs numpy and the OpenEXR Python package (python3 -m venv V && V/bin/pip install numpy OpenEXR; PYTHON=V/bin/python3).
# Usage: docs/measurements/reference-check.sh [PIPELINE_OUT]   (default out/pipeline)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release
P=${1:-$ROOT/out/pipeline}; PY=${PYTHON:-python3}; OUT=$P/reference-check; mkdir -p "$OUT"
FRAMES=$($PY -c "import json,sys; print(json.load(open(sys.argv[1]))['frames'])" "$P/renders/reference.json")
for s in 2999 3999; do
  [ -f "$OUT/ref-$s.json" ] || $B/msnet-render --scene "$P/scene.json" --method pt --spp "$FRAMES" --seed $s \
    --out "$OUT/ref-$s.exr" > /dev/null
done
$PY - "$P" "$OUT/ref-2999.exr" "$OUT/ref-3999.exr" <<'PY'
import json, sys
import numpy as np
import OpenEXR

def load(path):
    return OpenEXR.File(path).channels()['RGB'].pixels.astype(np.float64)

def noise_free(image, a, b):
    to_both = 0.5 * (((image - a) ** 2).mean() + ((image - b) ** 2).mean())
    noise = 0.5 * ((a - b) ** 2).mean()
    mean = (0.5 * (a + b)).mean()
    return np.sqrt(max(to_both - noise, 0.0)) / mean, np.sqrt(noise) / mean

out, a, b = sys.argv[1], load(sys.argv[2]), load(sys.argv[3])
report = json.load(open(f'{out}/report.json'))
print(f"references' own noise: the report's {report['reference-noise']:.4f}, the new pair's {noise_free(a, a, b)[1]:.4f}")
print('| method | budget (s) | noise-free, the report | noise-free, the new references | new / report |')
print('|---|---|---|---|---|')
for row in report['error-vs-time']:
    image = load(f"{out}/renders/{row['image'][:-4]}.exr")
    new, _ = noise_free(image, a, b)
    old = row['rel-rmse-noise-free']
    print(f"| {row['method']} | {row['budget-s']} | {old:.4f} | {new:.4f} | {new / old:.3f} |")
PY
