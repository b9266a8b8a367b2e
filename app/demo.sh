#!/bin/sh
# make demo: every style on the bundled street recording.
# With a display: live in a window, the next style every few seconds
# (--cycle-styles), its name over the picture and in the log; N goes on at once.
# Without one: each style rendered headless at its defaults to
# out/demo/street-STYLE.mp4, and a contact sheet, out/demo/contact-sheet.png:
# frame CONTACT_FRAME of each, labelled, three to a row; then the paths.
# usage: app/demo.sh [BUILD_DIR]   (DEMO_FRAMES=90 frames a style, DEMO_SECONDS=4 a style live)
set -eu
build=${1:-build}
cubism="$build/cubism"
clip=recordings/street-640x480.mp4
frames=${DEMO_FRAMES:-90}
seconds=${DEMO_SECONDS:-4}
out=out/demo
font=/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf  # fonts-dejavu-core

if [ -n "${DISPLAY:-}" ]; then
  echo "cubism: live on $clip, the next style every $seconds s (N: the next now, space: freeze, Tab: panel, q: quit)"
  exec "$cubism" live -v --input "$clip" --loop --no-panel --cycle-styles "$seconds"
fi

# The styles in the catalogue's order, each with its description's title
# ("voronoi<TAB>Cubist diamonds"), from what the binary says it has.
styles=$("$cubism" styles --json | python3 -c '
import json, sys
for entry in json.load(sys.stdin):
    if entry.get("kind") == "style":
        print(entry["name"] + "\t" + entry["description"].split(":")[0])
')
[ -n "$styles" ] || { echo "cubism: demo: \`$cubism styles --json\` listed no style" >&2; exit 1; }
[ -f "$font" ] || { echo "cubism: demo: no font $font (apt-get install fonts-dejavu-core)" >&2; exit 1; }
contact=$((frames > 60 ? 60 : frames - 1))  # well into the clip: the styles that build up have built up

mkdir -p "$out"
echo "cubism: no DISPLAY: rendering every style on $clip ($frames frames each) to $out/"
inputs="" clips="" chains="" stack="" layout="" i=0
tab=$(printf '\t')
while IFS="$tab" read -r style title; do
  echo "  $style ..."
  "$cubism" render -q --input "$clip" --style "$style" --frames "$frames" --out "$out/street-$style.mp4"
  # The label: the style's name, its title under it ("voronoi", "Cubist diamonds"; none where
  # the title is the name: "mondrian").
  printf '%s' "$style" >"$out/.name-$i.txt"
  if [ "$(echo "$title" | tr '[:upper:]' '[:lower:]')" = "$style" ]; then title=""; fi
  printf '%s' "$title" >"$out/.title-$i.txt"
  inputs="$inputs -i $out/street-$style.mp4"
  clips="$clips $out/street-$style.mp4"
  chains="$chains[$i:v]trim=start_frame=$contact:end_frame=$((contact + 1)),setpts=PTS-STARTPTS,scale=480:360,"
  box=":fontcolor=white:box=1:boxcolor=black@0.65:boxborderw=6"
  chains="${chains}drawtext=fontfile=$font:textfile=$out/.name-$i.txt:x=10:y=h-62:fontsize=26$box,"
  chains="${chains}drawtext=fontfile=$font:textfile=$out/.title-$i.txt:x=10:y=h-26:fontsize=16$box[t$i];"
  stack="$stack[t$i]"
  layout="$layout${layout:+|}$((i % 3 * 480))_$((i / 3 * 360))"
  i=$((i + 1))
done <<EOF
$styles
EOF

# shellcheck disable=SC2086
ffmpeg -v error -y $inputs -filter_complex "$chains${stack}xstack=inputs=$i:layout=$layout:fill=black[sheet]" \
  -map "[sheet]" -frames:v 1 -update 1 "$out/contact-sheet.png"
rm -f "$out"/.name-*.txt "$out"/.title-*.txt
echo "cubism: the clips and the contact sheet (frame $contact of each):"
for path in $clips "$out/contact-sheet.png"; do
  echo "  $path"
done
