#!/bin/sh
# make demo: with a display, the live window on a bundled recording in the
# mosaic style; without one, renders the bundled recordings headless to
# out/demo/ and prints the paths.
set -eu
build=${1:-build}
cubism="$build/cubism"
if [ -n "${DISPLAY:-}" ]; then
  echo "cubism: live on recordings/street-640x480.mp4 (space: freeze, q: quit)"
  exec "$cubism" live -v --input recordings/street-640x480.mp4 --style mosaic --loop
fi
mkdir -p out/demo
echo "cubism: no DISPLAY, rendering headless to out/demo/"
"$cubism" render --input recordings/street-640x480.mp4 --style mosaic --out out/demo/street-mosaic.mp4 \
  --stats out/demo/street-mosaic.json
"$cubism" render --input recordings/testsrc-320x240.mp4 --style mosaic --out out/demo/testsrc-hockney.mp4 \
  --set mosaic.grid_x=10 --set mosaic.grid_y=8 --set mosaic.rotation.var=12 --set mosaic.scale=1.15 \
  --set mosaic.scale.var=0.15 --set mosaic.time_offset.var=12 --set mosaic.texture=paper --lookahead 12
"$cubism" render --input recordings/street-640x480.mp4 --style mosaic --out out/demo/street-frames/ \
  --frames 25 --set mosaic.gap_fill=video --set mosaic.scale=0.85 --set mosaic.rotation.var=8
for f in out/demo/street-mosaic.mp4 out/demo/testsrc-hockney.mp4 out/demo/street-frames/; do
  echo "  $f"
done
