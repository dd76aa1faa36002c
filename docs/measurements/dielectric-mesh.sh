#!/usr/bin/env bash
# The path tracer inside a dielectric mesh at equal time, with the light samples through the mesh's facets and
# without them (only the rays that leave the medium find the light, as in Mitsuba 3): the blob at n = 1.35 under
# a sphere light and a dim environment (fixtures/scenes/blob-dielectric.json) at SIZE², noise-free errors against
# two path-traced references.
# Usage: docs/measurements/dielectric-mesh.sh [OUT_DIR] [SIZE] [REFERENCE_FRAMES] [SECONDS...]
set -euo pipefail
out=${1:-out/dielectric-mesh}
size=${2:-48}
frames=${3:-1024}
shift $(( $# < 3 ? $# : 3 ))
budgets=("${@:-10 40}")
root=$(cd "$(dirname "$0")/../.." && pwd)
cargo build --release -q -p msnet-render --bin msnet-render
render=$root/target/release/msnet-render
mkdir -p "$out"
python3 - "$root/fixtures/scenes/blob-dielectric.json" "$out/scene.json" "$size" <<'PY'
import json, os, sys
src, dst, size = sys.argv[1], sys.argv[2], int(sys.argv[3])
s = json.load(open(src))
s["camera"]["width"] = s["camera"]["height"] = size
s["medium"]["boundary"]["file"] = os.path.join(os.path.dirname(os.path.abspath(src)), s["medium"]["boundary"]["file"])
json.dump(s, open(dst, "w"))
PY
scene=$out/scene.json
[ -f "$out/ref.exr" ] || $render --scene "$scene" --out "$out/ref.exr" --method pt --spp "$frames" --seed 11
[ -f "$out/ref2.exr" ] || $render --scene "$scene" --out "$out/ref2.exr" --method pt --spp "$frames" --seed 12
for budget in ${budgets[@]}; do
  for samples in on off; do
    $render --scene "$scene" --out "$out/pt-$samples-${budget}s.exr" --method pt --spp 1000000000 \
      --time-budget "$budget" --seed 5 --refracted-light-samples "$samples" \
      --reference "$out/ref.exr" --reference2 "$out/ref2.exr" > /dev/null
    python3 - "$out/pt-$samples-${budget}s.json" "$samples" "$budget" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
nf = j["noise-free"]["image"]
print(f"light samples through the mesh {sys.argv[2]:3}, {sys.argv[3]:>3} s: {j['frames']:5} frames, "
      f"noise-free {nf['rel-rmse']:.4f} (reference noise {nf['reference-noise']:.4f})")
PY
  done
done
