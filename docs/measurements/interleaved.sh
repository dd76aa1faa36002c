#!/usr/bin/env bash
# Equal-time renders of path tracing, networks and table one after the other, for a host whose speed drifts.
# Path tracing, the fast method with the networks and with the
# full table, rendered one after the other at the same budget, REPS times with a seed per repeat, each against a
# pipeline run's long path-traced reference (full-image relative RMSE and the order-3+ and indirect terms alone).
# P: a `cargo xtask pipeline` output folder (its scene, table, weights and reference); B: the stage binaries.
# Usage: P=out/pipeline B=target/release OUT=out/interleaved docs/measurements/interleaved.sh [SECONDS] [REPS]
#        (defaults 16 and 2; 3 x SECONDS x REPS of rendering)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
P=${P:-$ROOT/out/pipeline}; B=${B:-$ROOT/target/release}; OUT=${OUT:-$ROOT/out/interleaved}
T=${1:-16}; REPS=${2:-2}; mkdir -p "$OUT"
for rep in $(seq 1 "$REPS"); do
  seed=$((100 + rep))
  for m in pt network table; do
    case $m in
      pt) F=(--method pt);;
      network) F=(--ms network --weights "$P/weights/weights.msnn");;
      table) F=(--ms table --table "$P/table");;
    esac
    "$B/msnet-render" --scene "$P/scene.json" "${F[@]}" --spp 1000000000 --time-budget "$T" --seed $seed \
      --reference "$P/renders/reference.exr" --out "$OUT/$m-$T-$rep.exr" > /dev/null 2>&1
    python3 - "$OUT/$m-$T-$rep.json" "$m" "$T" "$rep" <<'PY'
import json, sys
d = json.load(open(sys.argv[1])); m, t, rep = sys.argv[2:5]; e = d['rel-rmse-per-term']
terms = ', '.join(f"{k} {v:.4f}" for k, v in e.items() if k in ('order3plus', 'indirect') and v is not None)
print(f"{m:8s} {t} s repeat {rep}: {d['frames']} frames, rel. RMSE {d['rel-rmse']:.4f}, {terms}", flush=True)
PY
  done
done
