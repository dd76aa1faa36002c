#!/usr/bin/env bash
# Every fixture: each term of the fast method against the path tracer's, and both errors at equal time.
# Per fixture scene: every term of the fast method (defaults) against the path tracer's own term (whole image,
# interior, silhouette), and the error of both at equal wall time against a longer path-traced reference.
# Usage: docs/measurements/terms-equal-time.sh [SECONDS] [REFERENCE_SECONDS] [OUT_DIR]   (defaults 2, 20)
# Tables come from msnet-precompute --scene (32x50x16x8, 40k photons, with the boundary calibration).
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd); B=$ROOT/target/release; S=$ROOT/fixtures/scenes
T=${1:-2}; REF_T=${2:-20}; OUT=${3:-$ROOT/out/terms-equal-time}; mkdir -p "$OUT"; cd "$OUT"
for s in ${SCENES:-thick-sphere-nofloor thick-sphere thick-box milk-sphere forward-box thin-slab absorber}; do
  # A medium that does not scatter has no order >= 3 term (the pipeline's planner skips it too).
  MS="--ms table --table $s-table"
  if [ $s = absorber ]; then MS="--ms none"; else
    [ -f $s-table/table.json ] || $B/msnet-precompute --scene $S/$s.json --out $s-table --grid 32x50x16x8 --photons 40000 > /dev/null 2>&1
  fi
  [ -f ref-$s.json ] || $B/msnet-render --scene $S/$s.json --method pt --spp 100000000 --time-budget $REF_T --seed 99 --out ref-$s.exr > /dev/null
  $B/msnet-render --scene $S/$s.json --method pt --spp 100000000 --time-budget $T --seed 5 --out pt-$s.exr --reference ref-$s.exr > /dev/null
  $B/msnet-render --scene $S/$s.json $MS --spp 100000000 --time-budget $T --seed 6 --out fast-$s.exr --reference ref-$s.exr > /dev/null
  python3 - $s <<'PY'
import json, sys
s = sys.argv[1]
f = json.load(open(f'fast-{s}.json')); p = json.load(open(f'pt-{s}.json')); r = json.load(open(f'ref-{s}.json'))
print(f"## {s}: rel. RMSE at equal time: path tracer {p['rel-rmse']:.4f} ({p['frames']} frames), fast {f['rel-rmse']:.4f} ({f['frames']} frames; on its own terms {f['rel-rmse-same-terms'] or float('nan'):.4f}); fast: orders 1-2 {f['low-orders']}, indirect {f.get('indirect') or '-'}, {f['ms-boundary']}, {f['ms-sources']}")
print("| term | share of image | fast / ref (whole) | interior | silhouette | term rel. RMSE: fast | path tracer |")
print("|---|---|---|---|---|---|---|")
total = sum(sum(t['mean-rgb']) for t in r['terms'].values())
for t in sorted(r['terms']):
    ref = sum(r['terms'][t]['mean-rgb'])
    share = ref / total if total > 0 else 0
    if t in f['terms']:
        whole = sum(f['terms'][t]['mean-rgb']) / ref if ref > 0 else float('nan')
        reg = {k: (v.get(t) or {}).get('ratio') for k, v in (f['regions'] or {}).items()}
        fr = (f['rel-rmse-per-term'] or {}).get(t)
    else:
        whole, reg, fr = None, {}, None
    pr = (p['rel-rmse-per-term'] or {}).get(t)
    fmt = lambda v: '-' if v is None else f'{v:.3f}'
    print(f"| {t} | {share:.3f} | {fmt(whole) if t in f['terms'] else 'not computed'} | {fmt(reg.get('interior'))} | {fmt(reg.get('silhouette'))} | {fmt(fr)} | {fmt(pr)} |")
PY
done
