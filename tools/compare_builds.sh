#!/usr/bin/env bash
# Compares two furprt builds on the default scene: the bytes of their bakes and renders, then
# `furprt bench` alternating between them. For restructurings that must not change behaviour.
#
#   bash tools/compare_builds.sh OLD_BIN NEW_BIN [ROUNDS]
#
# Bakes: the CPU sweep and march, the GPU sweep and march in f16 and f32; renders: each mode
# at 320×256 as PNG, and texture mode as EXR. furprt writes every file deterministically, so
# equal builds give equal sha256 sums. Then ROUNDS (default 3) alternating runs of
# `furprt bench --json --frames 5` per build, one JSON line each, prefixed by `old` or `new`.
# Exits 1 if any output differs.
set -euo pipefail
old=$(realpath "$1"); new=$(realpath "$2"); rounds=${3:-3}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
printf '[bake]\nmethod = "march"\n' > "$work/march.toml"
printf '[bake]\nstorage = "f32"\n' > "$work/f32.toml"
printf '[bake]\nmethod = "march"\nstorage = "f32"\n' > "$work/march-f32.toml"
outputs() {
  local bin=$1 dir=$2; mkdir -p "$dir"; cd "$dir"
  "$bin" bake --device cpu -o cpu-sweep.exr 2>/dev/null
  "$bin" bake "$work/march.toml" --device cpu -o cpu-march.exr 2>/dev/null
  "$bin" bake --device gpu -o gpu-sweep-f16.exr 2>/dev/null
  "$bin" bake "$work/f32.toml" --device gpu -o gpu-sweep-f32.exr 2>/dev/null
  "$bin" bake "$work/march.toml" --device gpu -o gpu-march-f16.exr 2>/dev/null
  "$bin" bake "$work/march-f32.toml" --device gpu -o gpu-march-f32.exr 2>/dev/null
  for m in texture fragment floor; do
    "$bin" render --no-cache --mode $m --width 320 --height 256 -o render-$m.png 2>/dev/null
  done
  "$bin" render --no-cache --width 320 --height 256 -o render-texture.exr 2>/dev/null
  sha256sum ./*.exr ./*.png
}
outputs "$old" "$work/old" > "$work/old.sha"
outputs "$new" "$work/new" > "$work/new.sha"
cat "$work/new.sha"
if ! diff "$work/old.sha" "$work/new.sha" >&2; then
  echo "compare_builds: the outputs differ" >&2
  exit 1
fi
echo "compare_builds: all outputs identical" >&2
for r in $(seq 1 "$rounds"); do
  for b in old new; do
    bin=$old; [ $b = new ] && bin=$new
    "$bin" bench --json --frames 5 2>/dev/null | sed "s/^/$b $r /"
  done
done
