#!/usr/bin/env bash
# The pixels' draws, independent against Sobol, at equal time: path tracing and the fast method with the networks,
# each with both samplers, alternating, against the references and networks a pipeline run left. Prints the
# frames and the noise-free relative RMSE (DESIGN.md §7) of the image and of each term.
# Usage: docs/measurements/sampler.sh PIPELINE_DIR [SECONDS] [ROUNDS] [EXTRA msnet-render FLAGS...]
#   PIPELINE_DIR: what `cargo xtask pipeline` wrote (out/pipeline). RENDER=path/to/msnet-render renders with
#   another build.
set -euo pipefail
dir=${1:?usage: sampler.sh PIPELINE_DIR [SECONDS] [ROUNDS] [FLAGS...]}
budget=${2:-4}
rounds=${3:-2}
shift $(( $# < 3 ? $# : 3 ))
root=$(cd "$(dirname "$0")/../.." && pwd)
if [ -z "${RENDER:-}" ]; then
  cargo build --release -q -p msnet-render --bin msnet-render
  RENDER=$root/target/release/msnet-render
fi
out=$dir/sampler
mkdir -p "$out"
common=(--scene "$dir/scene.json" --spp 1000000000 --time-budget "$budget"
        --reference "$dir/renders/reference.exr" --reference2 "$dir/renders/reference2.exr" "$@")
for round in $(seq 1 "$rounds"); do
  for method in pt network; do
    for sampler in independent sobol; do
      name=$method-$sampler-${budget}s-$round
      if [ $method = pt ]; then flags=(--method pt); else flags=(--ms network --weights "$dir/weights/weights.msnn"); fi
      "$RENDER" "${common[@]}" "${flags[@]}" --sampler $sampler --seed $((10 + round)) --out "$out/$name.exr" > /dev/null
      python3 - "$out/$name.json" "$name" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
nf = j["noise-free"]
terms = " ".join(
    f"{t} {v['rel-rmse']:.4f}" for t, v in sorted(nf["per-term"].items()) if v and v.get("rel-rmse") is not None
)
print(f"{sys.argv[2]}: {j['frames']} frames, image {nf['image']['rel-rmse']:.4f}; {terms}")
PY
    done
  done
done
