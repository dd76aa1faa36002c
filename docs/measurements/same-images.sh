#!/usr/bin/env bash
# Whether a change leaves the images of the scenes it should not touch the same to the bit: the same inputs and
# seed rendered by another build of msnet-render (OLD, e.g. built from an earlier commit with
# `git worktree add /tmp/old COMMIT && CARGO_TARGET_DIR=/tmp/oldbuild cargo build --release -p msnet-render`) and
# by this one, every term's EXR compared byte for byte. Needs the tables of earlier pipeline runs: the gallery's
# (docs/measurements/gallery.sh), out/thick-sphere-dielectric and out/thick-torus. NEW_ARGS are passed to this
# build only (a switch the old one lacks, e.g. NEW_ARGS="--returning-light off").
# Usage: docs/measurements/same-images.sh OLD_BINARY
set -u
root=$(cd "$(dirname "$0")/../.." && pwd)
old=${1:?usage: same-images.sh OLD_BINARY}
cargo build --release -q -p msnet-render --bin msnet-render
new=$root/target/release/msnet-render
out=$(mktemp -d)
run() { # NAME ARGS...
  local name=$1; shift
  "$old" "$@" --out "$out/$name-old.exr" > /dev/null 2>&1
  "$new" "$@" ${NEW_ARGS:-} --out "$out/$name-new.exr" > /dev/null 2>&1
  local same=yes
  for f in "$out/$name"-old*.exr; do cmp -s "$f" "${f/-old/-new}" || same=no; done
  echo "$name: $(ls "$out/$name"-old*.exr | wc -l) images, identical: $same"
}
cd "$root"
for d in thick-sphere thick-box milk-sphere forward-box; do
  run "$d" --scene out/gallery/$d/scene.json --ms table --table out/gallery/$d/table --spp 8 --seed 3
done
run thick-sphere-dielectric --scene out/thick-sphere-dielectric/scene.json --ms table \
  --table out/thick-sphere-dielectric/table --spp 4 --seed 3
run thick-torus-pt --scene out/thick-torus/scene.json --method pt --spp 16 --seed 3
run thick-torus-fast --scene out/thick-torus/scene.json --ms table --table out/thick-torus/table --spp 8 --seed 3
