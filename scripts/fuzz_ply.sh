#!/usr/bin/env bash
# Builds the scene-reader fuzzer (src/posecompass/scene/ply_fuzzer.cc) with
# clang++ and libFuzzer, AddressSanitizer and UndefinedBehaviorSanitizer, and
# runs it for a bounded time on a small generated seed corpus.
#
# Usage: scripts/fuzz_ply.sh [seconds (default 30)] [work folder (default build-fuzz)]
# Findings (crash-*, leak-*, timeout-*) are written to the work folder; the
# script exits non-zero when libFuzzer finds one.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-30}"
work="${2:-build-fuzz}"
cxx="${FUZZ_CXX:-clang++}"
mkdir -p "$work/corpus" "$work/seeds"

sources=(
  src/posecompass/scene/ply_fuzzer.cc
  src/posecompass/scene/scene_io.cc
  src/posecompass/scene/scene_checks.cc
  src/posecompass/scene/ply_header.cc
  src/posecompass/scene/ply_reader.cc
  src/posecompass/scene/ply_binary_rows.cc
  src/posecompass/scene/ply_ascii_rows.cc
  src/posecompass/scene/ply_writer.cc
  src/posecompass/scene/splat_reader.cc
  src/posecompass/scene/spz_reader.cc
  src/posecompass/util/files.cc
)
binary="$work/ply_fuzzer"
newer=""
if [[ -x "$binary" ]]; then
  newer=$(find src/posecompass/scene src/posecompass/util -newer "$binary" \
          \( -name '*.cc' -o -name '*.h' \) -print -quit)
fi
if [[ ! -x "$binary" || -n "$newer" ]]; then
  echo "fuzz_ply: building $binary with $cxx"
  # shellcheck disable=SC2046
  "$cxx" -std=c++20 -O1 -g -fno-omit-frame-pointer \
    -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
    -Isrc $(pkg-config --cflags spdlog fmt libzstd zlib) \
    "${sources[@]}" -o "$binary" \
    $(pkg-config --libs spdlog fmt libzstd zlib)
fi

# Seeds: small valid files of each kind the reader takes.
required="property float x
property float y
property float z
property float f_dc_0
property float f_dc_1
property float f_dc_2
property float opacity
property float scale_0
property float scale_1
property float scale_2
property float rot_0
property float rot_1
property float rot_2
property float rot_3"
printf 'ply\nformat ascii 1.0\ncomment seed\nelement vertex 2\n%s\nproperty list uchar int ids\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 1 2 0.5 -0.5 1 inf -3 -3 -3 1 0 0 0 2 4 5\n1e-3 2 3 0 0 0 -inf -2 -1 -4 0.5 0.5 0.5 0.5 0\n3 0 1 2\n' \
  "$required" > "$work/seeds/ascii.ply"
one='\x00\x00\x80\x3f'
zero='\x00\x00\x00\x00'
row="$zero$one$zero$one$zero$one$one$one$one$one$one$zero$zero$zero"
{
  printf 'ply\nformat binary_little_endian 1.0\nelement camera 1\nproperty uchar id\nelement vertex 2\n%s\nproperty double extra\nend_header\n' "$required"
  printf '\x07'
  printf "$row$zero$zero"
  printf "$row$one$zero"
} > "$work/seeds/binary.ply"
{
  printf 'ply\nformat binary_big_endian 1.0\nelement vertex 1\n%s\nend_header\n' "$required"
  printf '\x3f\x80\x00\x00%.0s' {1..14}
} > "$work/seeds/big_endian.ply"
printf "$one$one$one$one$one$one"'\xc0\x40\x80\xff\xff\x80\x80\x80' > "$work/seeds/one.splat"

# SPZ seeds: two splats of SH degree 1 as version 2 and 3 (gzip) and, when
# the zstd tool is there, version 4.
le() {  # value, byte count: little-endian bytes
  local i
  for ((i = 0; i < $2; i++)); do printf "\\x$(printf %02x $((($1 >> (8 * i)) & 255)))"; done
}
spz_streams() {  # version; writes positions alphas colours scales rotations sh
  printf '\x00\x10\x00\x00\xf0\xff\x00\x00\x01%.0s' 1 2 > "$work/s0"
  printf '\x80\xff' > "$work/s1"
  printf '\x20\x80\xe0\x90\x70\x80' > "$work/s2"
  printf '\x60\x70\x80\x50\x50\x50' > "$work/s3"
  if (($1 >= 3)); then printf '\x00\x00\x00\xc0\x12\x34\x56\x40' > "$work/s4"
  else printf '\x80\x80\x80\x90\x70\x80' > "$work/s4"; fi
  printf '\x80\x90\x70%.0s' 1 2 3 4 5 6 > "$work/s5"
}
for version in 2 3; do
  spz_streams "$version"
  { printf 'NGSP'; le "$version" 4; le 2 4; printf '\x01\x0c\x00\x00'
    cat "$work"/s[0-5]; } | gzip -c -n > "$work/seeds/v$version.spz"
done
if command -v zstd > /dev/null; then
  spz_streams 4
  for s in 0 1 2 3 4 5; do zstd -q -c "$work/s$s" > "$work/z$s"; done
  {
    printf 'NGSP'; le 4 4; le 2 4; printf '\x01\x0c\x00\x06'; le 32 4; le 0 12
    for s in 0 1 2 3 4 5; do le "$(wc -c < "$work/z$s")" 8; le "$(wc -c < "$work/s$s")" 8; done
    cat "$work"/z[0-5]
  } > "$work/seeds/v4.spz"
fi
rm -f "$work"/s[0-5] "$work"/z[0-5]

cat > "$work/ply.dict" <<'DICT'
"ply\x0a"
"format "
"ascii"
"binary_little_endian"
"binary_big_endian"
" 1.0\x0a"
"element "
"vertex"
"face"
"property "
"list "
"char "
"uchar "
"short "
"ushort "
"int "
"uint "
"float "
"double "
"float32 "
"float64 "
"f_dc_0"
"f_rest_0"
"f_rest_44"
"opacity"
"scale_0"
"rot_0"
"comment "
"end_header\x0a"
"nan"
"inf"
"-inf"
"NGSP"
"\x1f\x8b"
DICT

echo "fuzz_ply: running for ${seconds}s"
"$binary" -max_total_time="$seconds" -max_len=8192 -timeout=10 -rss_limit_mb=2048 \
  -dict="$work/ply.dict" -artifact_prefix="$work/" -print_final_stats=1 \
  "$work/corpus" "$work/seeds"
