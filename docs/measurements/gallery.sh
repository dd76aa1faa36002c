#!/usr/bin/env bash
# The gallery (docs/gallery.md): each fixture's default pipeline at one budget, its images and noise-free errors.
# Runs `cargo xtask pipeline --scene fixtures/scenes/NAME.json --seconds SECONDS` per fixture (default quality: the
# scene's own table and networks, two independent path-traced references), copies the reference, path tracing and
# fast-method PNGs to docs/gallery/, and prints one markdown table row per fixture from its report.json.
# Usage: docs/measurements/gallery.sh [SECONDS] [OUT_DIR]   (defaults 4, out/gallery); SCENES="a b" picks fixtures.
# A fixture whose pipeline already ran in OUT_DIR/NAME is reused (the pipeline caches every unchanged stage).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
T=${1:-4}; OUT=${2:-$ROOT/out/gallery}; G=$ROOT/docs/gallery; mkdir -p "$OUT" "$G"
cd "$ROOT"
for s in ${SCENES:-thick-sphere thick-box milk-sphere forward-box}; do
  cargo xtask pipeline --scene fixtures/scenes/$s.json --seconds "$T" --out "$OUT/$s" > "$OUT/$s.log"
  cp "$OUT/$s/renders/reference.png" "$G/$s-reference.png"
  cp "$OUT/$s/renders/pt-${T}s.png" "$G/$s-pt.png"
  cp "$OUT/$s/renders/vrl-network-${T}s.png" "$G/$s-network.png"
done
python3 - "$OUT" "$T" ${SCENES:-thick-sphere thick-box milk-sphere forward-box} <<'PY'
import json, sys
out, budget, scenes = sys.argv[1], float(sys.argv[2]), sys.argv[3:]
print('| fixture | reference noise | path tracing | fast, networks | fast, full table | order 3+ fast / path tracer (R / G / B) |')
print('|---|---|---|---|---|---|')
for s in scenes:
    r = json.load(open(f'{out}/{s}/report.json'))
    rows = {row['method']: row for row in r['error-vs-time'] if row['budget-s'] == budget}
    def fig(m):
        row = rows.get(m)
        if row is None:
            return '—'
        nf = row['noise-free']['image']
        tag = '' if nf['resolved'] else ' (unresolved)'
        return f"{nf['rel-rmse']:.4f}{tag}, {row['frames']} frames"
    ref = json.load(open(f'{out}/{s}/renders/reference.json'))['terms']
    ref2 = json.load(open(f'{out}/{s}/renders/reference2.json'))['terms']
    net = rows.get('vrl+network', {}).get('terms', {}).get('order3plus')
    bias = '—'
    if net and 'order3plus' in ref:
        bias = ' / '.join(f"{net['mean-rgb'][c] / (0.5 * (ref['order3plus']['mean-rgb'][c] + ref2['order3plus']['mean-rgb'][c])):.3f}" for c in range(3))
    print(f"| {s} | {r['reference-noise']:.4f} | {fig('pt')} | {fig('vrl+network')} | {fig('vrl+table')} | {bias} |")
PY
