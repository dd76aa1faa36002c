#!/usr/bin/env bash
# Area and environment lights at equal time: the default sphere under a sphere light and a dim environment
# (fixtures/scenes/thick-sphere-lamp.json), path tracing against the fast method with the full table, noise-free
# errors against two path-traced references, and the per-term bias by region.
# Usage: docs/measurements/area-lights.sh TABLE_DIR [OUT_DIR] [REFERENCE_FRAMES]
#   TABLE_DIR: the default pipeline's table (cargo xtask pipeline writes out/pipeline/table).
set -euo pipefail
table=${1:?usage: area-lights.sh TABLE_DIR [OUT_DIR] [REFERENCE_FRAMES]}
out=${2:-out/area-lights}
frames=${3:-6000}
root=$(cd "$(dirname "$0")/../.." && pwd)
scene=$root/fixtures/scenes/thick-sphere-lamp.json
cargo build --release -q -p msnet-render --bin msnet-render
render=$root/target/release/msnet-render
mkdir -p "$out"
$render --scene "$scene" --out "$out/ref.exr" --method pt --spp "$frames" --seed 11
$render --scene "$scene" --out "$out/ref2.exr" --method pt --spp "$frames" --seed 12
for budget in 4 16; do
  common=(--scene "$scene" --time-budget "$budget" --spp 100000000 --reference "$out/ref.exr" --reference2 "$out/ref2.exr")
  $render "${common[@]}" --out "$out/pt$budget.exr" --method pt --seed 6
  $render "${common[@]}" --out "$out/vrl$budget.exr" --method vrl --ms table --table "$table" --seed 5
done
python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
for name in ["pt4", "vrl4", "pt16", "vrl16"]:
    j = json.load(open(f"{out}/{name}.json"))
    nf = j["noise-free"]
    terms = " ".join(f"{k} {v['rel-rmse']:.4f}" for k, v in nf["per-term"].items())
    print(f"{name}: {j['frames']} frames, noise-free {nf['image']['rel-rmse']:.4f} ({terms})")
    r = j["regions"]
    ratios = " ".join(
        f"{t} {r['interior'][t]['ratio']:.3f}/{r['silhouette'][t]['ratio']:.3f}"
        for t in ["order1", "order2", "order3plus", "indirect", "total"])
    print(f"    render / reference, interior / silhouette: {ratios}")
PY
