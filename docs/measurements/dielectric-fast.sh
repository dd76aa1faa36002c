#!/usr/bin/env bash
# The fast method behind a dielectric boundary against path tracing: a table precomputed for the scene (its
# calibration behind the boundary included), two path-traced references of REF_SECONDS each, the order-3+ term
# per region (render / reference), and the full image's noise-free error at 4 and 16 s for both methods.
# Usage: docs/measurements/dielectric-fast.sh [SCENE] [OUT_DIR] [SIZE] [REF_SECONDS]
#   (defaults fixtures/scenes/thick-sphere-dielectric.json, out/dielectric-fast, 64, 90)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
source_scene=${1:-$root/fixtures/scenes/thick-sphere-dielectric.json}
out=${2:-out/dielectric-fast}
size=${3:-64}
seconds=${4:-90}
cargo build --release -q -p msnet-render --bin msnet-render -p msnet-table --bin msnet-precompute
render=$root/target/release/msnet-render
mkdir -p "$out"
scene=$out/scene.json
"$root/docs/measurements/scene-at-size.py" "$source_scene" "$scene" "$size"
"$root/target/release/msnet-precompute" --scene "$scene" --out "$out/table" --events 5e8
for seed in 1 2; do
  $render --scene "$scene" --method pt --time-budget "$seconds" --spp 100000000 --seed $seed --out "$out/ref$seed.exr"
done
refs=(--reference "$out/ref1.exr" --reference2 "$out/ref2.exr")
$render --scene "$scene" --ms table --table "$out/table" --orders 3+ --time-budget 30 --spp 100000000 "${refs[@]}" \
  --out "$out/order3.exr"
for budget in 4 16; do
  common=(--scene "$scene" --time-budget "$budget" --spp 100000000 --seed 11 "${refs[@]}")
  $render "${common[@]}" --method pt --out "$out/pt$budget.exr"
  $render "${common[@]}" --ms table --table "$out/table" --out "$out/fast$budget.exr"
done
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
r = json.load(open(f"{out}/order3.json"))["regions"]
print("order 3+, fast / path tracer: " + ", ".join(f"{k} {v['order3plus']['ratio']:.3f}" for k, v in r.items()))
for name in ["pt4", "fast4", "pt16", "fast16"]:
    j = json.load(open(f"{out}/{name}.json"))
    image = j["noise-free"]["image"]
    resolved = "" if image["resolved"] else " (below the references' noise)"
    print(f"{name}: {j['frames']} frames, noise-free {image['rel-rmse']:.4f}{resolved}, reference noise {image['reference-noise']:.4f}")
PY
