#!/usr/bin/env bash
# The fast method's returning light (the medium's light that leaves it and comes back without a surface,
# `msnet_render::integrator::returning`) on a mesh that sees itself: a table precomputed for the scene, two
# path-traced references of REF_SECONDS each, order 3+ per channel and region (render / references) with
# --returning-light on and off (same seed, 30 s each), and the full image's noise-free error at 4 and 16 s for path
# tracing and the fast method with and without it.
# Usage: docs/measurements/returning-light.sh [SCENE] [OUT_DIR] [SIZE] [REF_SECONDS]
#   (defaults fixtures/scenes/torus.json, out/returning-torus, 64, 60)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
source_scene=${1:-$root/fixtures/scenes/torus.json}
out=${2:-out/returning-torus}
size=${3:-64}
seconds=${4:-60}
cargo build --release -q -p msnet-render --bin msnet-render -p msnet-table --bin msnet-precompute
render=$root/target/release/msnet-render
mkdir -p "$out"
scene=$out/scene.json
"$root/docs/measurements/scene-at-size.py" "$source_scene" "$scene" "$size"
[ -f "$out/table/table.json" ] || "$root/target/release/msnet-precompute" --scene "$scene" --out "$out/table" --events 5e8
for seed in 1 2; do
  [ -f "$out/ref$seed.json" ] ||
    $render --scene "$scene" --method pt --time-budget "$seconds" --spp 100000000 --seed $seed --out "$out/ref$seed.exr"
done
refs=(--reference "$out/ref1.exr" --reference2 "$out/ref2.exr")
for switch in on off; do
  $render --scene "$scene" --ms table --table "$out/table" --orders 3+ --time-budget 30 --spp 100000000 --seed 5 \
    --returning-light $switch "${refs[@]}" --out "$out/order3-$switch.exr"
done
for budget in 4 16; do
  common=(--scene "$scene" --time-budget "$budget" --spp 100000000 --seed 11 "${refs[@]}")
  $render "${common[@]}" --method pt --out "$out/pt$budget.exr"
  for switch in on off; do
    $render "${common[@]}" --ms table --table "$out/table" --returning-light $switch --out "$out/fast$budget-$switch.exr"
  done
done
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
ref = [json.load(open(f"{out}/ref{s}.json"))["terms"]["order3plus"]["mean-rgb"] for s in (1, 2)]
ref = [(a + b) / 2 for a, b in zip(*ref)]
for switch in ["on", "off"]:
    j = json.load(open(f"{out}/order3-{switch}.json"))
    rgb = " / ".join(f"{m / r:.3f}" for m, r in zip(j["terms"]["order3plus"]["mean-rgb"], ref))
    regions = ", ".join(f"{k} {v['order3plus']['ratio']:.3f} ({v['pixels']} pixels)" if v["pixels"] else f"{k}: no pixels"
                        for k, v in j["regions"].items())
    print(f"order 3+, fast / path tracer, returning light {switch}: R / G / B {rgb}; {regions}")
for name in ["pt4", "fast4-on", "fast4-off", "pt16", "fast16-on", "fast16-off"]:
    j = json.load(open(f"{out}/{name}.json"))
    image = j["noise-free"]["image"]
    resolved = "" if image["resolved"] else " (below the references' noise)"
    print(f"{name}: {j['frames']} frames, noise-free {image['rel-rmse']:.4f}{resolved}, reference noise {image['reference-noise']:.4f}")
PY
