#!/usr/bin/env bash
# The noise of a render at a wall-time budget, from two render seeds.
# Two renders with different seeds, relative RMSE between them / sqrt 2,
# and the per-term mean ratio to a reference render's sidecar (REF.json beside REF.exr).
# Usage: docs/measurements/noise.sh LABEL SCENE REF.exr SECONDS [msnet-render flags...]
# e.g.   docs/measurements/noise.sh camera4 fixtures/scenes/thick-sphere.json out/pt.exr 2 --orders 3+ --ms table --table out/table
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release
L=$1; SC=$2; REF=$3; T=$4; shift 4
TMP=$(mktemp -d)
$B/msnet-render --scene "$SC" --spp 1000000 --time-budget "$T" --seed 11 --out $TMP/a.exr "$@" > /dev/null
$B/msnet-render --scene "$SC" --spp 1000000 --time-budget "$T" --seed 13 --out $TMP/b.exr --compare-to $TMP/a.exr --reference "$REF" "$@" > /dev/null
python3 - "$L" "${REF%.exr}.json" "$TMP/b.json" <<'PY'
import json, sys
label, ref, new = sys.argv[1:4]
d = json.load(open(new)); r = json.load(open(ref))
out = [label, 'frames', d['frames'], 'noise %.3f' % (d['rel-rmse-vs-compare'] / 2 ** 0.5)]
for t in d['terms']:
    if t in r['terms']:
        a = d['terms'][t]['mean-rgb']; b = r['terms'][t]['mean-rgb']
        out.append('%s %s' % (t, [round(x / y, 3) if y else None for x, y in zip(a, b)]))
print(*out)
PY
rm -rf "$TMP"
