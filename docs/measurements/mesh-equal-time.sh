#!/usr/bin/env bash
# A mesh scene's equal-time rows again, against the references and networks a pipeline run left: path tracing
# and the fast method with the networks at 1, 4 and 16 s, noise-free errors (DESIGN.md §7), budget by budget.
# Usage: docs/measurements/mesh-equal-time.sh PIPELINE_DIR [SECONDS...]
#   PIPELINE_DIR: what `cargo xtask pipeline --scene fixtures/scenes/thick-torus.json --size 64 --seconds 1,4,16
#   --reference-spp 4096` wrote (out/thick-torus). RENDER=path/to/msnet-render renders with another build.
set -euo pipefail
dir=${1:?usage: mesh-equal-time.sh PIPELINE_DIR [SECONDS...]}
shift
budgets=("${@:-1 4 16}")
root=$(cd "$(dirname "$0")/../.." && pwd)
if [ -z "${RENDER:-}" ]; then
  cargo build --release -q -p msnet-render --bin msnet-render
  RENDER=$root/target/release/msnet-render
fi
out=$dir/equal-time
mkdir -p "$out"
for budget in ${budgets[@]}; do
  common=(--scene "$dir/scene.json" --spp 1000000000 --time-budget "$budget" --seed 7
          --reference "$dir/renders/reference.exr" --reference2 "$dir/renders/reference2.exr")
  "$RENDER" "${common[@]}" --method pt --out "$out/pt-${budget}s.exr" > /dev/null
  "$RENDER" "${common[@]}" --ms network --weights "$dir/weights/weights.msnn" --out "$out/network-${budget}s.exr" > /dev/null
  for name in pt network; do
    python3 - "$out/$name-${budget}s.json" "$name" "$budget" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
nf = j["noise-free"]
o3 = nf["per-term"]["order3plus"]["rel-rmse"]
r = j["regions"]
ratio = " / ".join(f"{r[k]['order3plus']['ratio']:.3f}" for k in ["interior", "silhouette"])
print(f"{sys.argv[2]:8} {sys.argv[3]:>3} s: {j['frames']:5} frames, noise-free {nf['image']['rel-rmse']:.4f}, "
      f"order 3+ {o3:.4f}, order 3+ / reference (interior / silhouette) {ratio}")
PY
  done
done
