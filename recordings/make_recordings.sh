#!/usr/bin/env bash
# Regenerates the committed input clips in recordings/ (H.264 yuv420p, 25 fps,
# a keyframe every second, index up front). Run from anywhere.
# usage: recordings/make_recordings.sh [PATH_TO_CUBISM]
# Part 1 needs the ffmpeg CLI alone; part 2 also needs a built `cubism`
# (`make recordings` passes it) and is skipped, saying so, without one.
set -euo pipefail
cubism=${1:-}
[ -z "$cubism" ] || cubism=$(realpath "$cubism")
cd "$(dirname "$0")"
command -v ffmpeg >/dev/null || { echo "make_recordings.sh: ffmpeg not found" >&2; exit 1; }

# A fixed thread count and bit-exact muxing: the same ffmpeg build gives the same bytes.
encode=(-c:v libx264 -preset slow -pix_fmt yuv420p -g 25 -movflags +faststart -threads 4
        -fflags +bitexact -map_metadata -1 -an)
ff=(ffmpeg -nostdin -hide_banner -loglevel error -y)

# ---- Part 1: clips drawn by ffmpeg's own sources.

# testsrc-320x240.mp4: ffmpeg's testsrc2 pattern, 6 s.
"${ff[@]}" -f lavfi -i testsrc2=size=320x240:rate=25 -frames:v 150 "${encode[@]}" -crf 26 testsrc-320x240.mp4

# mandelbrot-640x480.mp4: a slow zoom into the Mandelbrot set, 8 s, for benchmarks.
# The fractal boundary is softened a little (and the crf is 28) to keep the clip small.
"${ff[@]}" -f lavfi -i mandelbrot=size=640x480:rate=25,gblur=sigma=1.0 -frames:v 200 "${encode[@]}" -crf 28 \
  mandelbrot-640x480.mp4

# street-640x480.mp4: a drawn street, 6 s. One still of sky, buildings with windows,
# trees, sidewalk and road gets grain at two scales; vehicles cross it in both
# directions at different speeds, pedestrians walk, and the camera pans and bobs
# over it, with a little sensor noise: several motions, occlusion, texture.
# geq variables: 0 building column, 1 roof line, 2 in a building, 3 a window, 4 a tree crown, 5 a trunk.
scene='st(0,floor(X/96));st(1,110+mod(ld(0)*71,140));st(2,between(Y,ld(1),330)*between(mod(X,96),6,89));'
scene+='st(3,ld(2)*lt(mod(X-6,16),9)*between(mod(Y-ld(1)-14,26),0,14)*gt(Y,ld(1)+12)*lt(Y,318));'
scene+='st(4,lt(hypot(mod(X+60,230)-115,(Y-272)*1.25),44));st(5,lt(abs(mod(X+60,230)-115),5)*between(Y,290,336))'
# Each building has its own tint, darker towards the street, its left half lit.
shade='(1.0-0.35*(Y-ld(1))/(330-ld(1))+0.12*lt(mod(X,96),48))'
street_plane() {  # one channel: $1 sky, $2 building, $3 window, $4 tree, $5 sidewalk, $6 road
  echo "$scene;if(ld(4),$4,if(ld(5),60,if(lt(Y,330),if(ld(2),if(ld(3),$3,$2),$1),if(lt(Y,362),$5,if(between(Y,458,462)*lt(mod(X,90),48),215,$6)))))"
}
red=$(street_plane '120+Y*0.12' "(80+mod(ld(0)*37,80))*$shade" '40+mod(X*7+Y*3,45)' '52+0.2*(Y-228)' '150-0.2*(Y-330)' '74+0.05*(Y-362)')
green=$(street_plane '160+Y*0.1' "(66+mod(ld(0)*53,60))*$shade" '50+mod(X*5,35)' '92+0.3*(Y-228)' '142-0.2*(Y-330)' '76+0.05*(Y-362)')
blue=$(street_plane '222-Y*0.05' "(58+mod(ld(0)*29,50))*$shade" '70+mod(Y*11,50)' '40+0.1*(Y-228)' '128-0.2*(Y-330)' '80+0.05*(Y-362)')
still="color=c=black:s=800x600:r=25:d=0.04,format=rgb24,geq=r='$red':g='$green':b='$blue',format=yuv444p,"
still+="noise=c0s=40:c0f=u,gblur=sigma=2.5,noise=alls=10:allf=u,gblur=sigma=0.7,loop=loop=149:size=1,setpts=N/25/TB"
vehicle() {  # $1 colour, $2 width, $3 height: a body with two windows and two wheels
  local w=$2 h=$3 glass=0x2a3038 tyre=0x141414
  echo "color=c=$1:s=${w}x${h}:r=25,drawbox=x=$((w / 6)):y=3:w=$((w / 3)):h=$((h / 3)):c=$glass:t=fill,drawbox=x=$((w / 2 + 4)):y=3:w=$((w / 3)):h=$((h / 3)):c=$glass:t=fill,drawbox=x=$((w / 8)):y=$((h - 12)):w=16:h=12:c=$tyre:t=fill,drawbox=x=$((w - w / 8 - 16)):y=$((h - 12)):w=16:h=12:c=$tyre:t=fill,gblur=sigma=1.0"
}
"${ff[@]}" -filter_complex "
$still[bg];
$(vehicle 0xa8241c 130 46)[car1];
$(vehicle 0x2a4f9a 110 42)[car2];
$(vehicle 0xd8c070 190 70)[truck];
color=c=0x30302a:s=14x44:r=25[walker1];
color=c=0x7a3a60:s=14x40:r=25[walker2];
[bg][truck]overlay=x='mod(t*70+500,1100)-200':y=372:shortest=1[s1];
[s1][car1]overlay=x='mod(t*190,1000)-150':y=404[s2];
[s2][car2]overlay=x='850-mod(t*140+200,1000)':y=492[s3];
[s3][walker1]overlay=x='120+t*22':y=300[s4];
[s4][walker2]overlay=x='700-t*16':y=304[s5];
[s5]crop=w=640:h=480:x='80+70*sin(2*PI*t/6)':y='60+25*sin(2*PI*t/3)',noise=alls=2:allf=t[out]" \
  -map "[out]" -frames:v 150 "${encode[@]}" -crf 26 street-640x480.mp4

# ---- Part 2: Cubism's own synthetic scenes, rendered by `cubism render` through
# the identity mosaic (one tile, no perturbation: the input unchanged) to PNG,
# then encoded like the clips above.
identity=(--style mosaic -q --set mosaic.texture=none)
for setting in grid_x=1 grid_y=1 scale=1 scale.var=0 offset_x.var=0 offset_y.var=0 rotation.var=0 zoom.var=0 \
               time_offset.var=0; do
  identity+=(--set "mosaic.$setting")
done
from_synthetic() {  # $1 URI, $2 clip name, $3 crf
  local frames
  frames=$(mktemp -d)
  "$cubism" render --input "$1" --out "$frames/" "${identity[@]}"
  "${ff[@]}" -framerate 25 -i "$frames/frame_%05d.png" "${encode[@]}" -crf "$3" "$2"
  rm -rf "$frames"
}
if [ -n "$cubism" ]; then
  # ball-320x240.mp4: the paper's Figure 2, a red ball bouncing over a textured background, 6 s.
  from_synthetic 'synth:ball?size=320x240&frames=150' ball-320x240.mp4 24
  # index-320x240.mp4: the frame-index pattern, 4 s; tests read each frame's index back
  # from the decoded pixels (no frame lost, none repeated, in order).
  from_synthetic 'synth:index?size=320x240&frames=100' index-320x240.mp4 20
else
  echo "recordings: part 2 (ball, index) skipped: no cubism binary given" >&2
fi

# Everything committed here must stay under 1.5 MB together.
du -cb ./*.mp4 | tail -n 1 | awk '{ printf "recordings: %.0f kB of clips\n", $1 / 1000; if ($1 > 1500000) { print "recordings: over the 1.5 MB budget" > "/dev/stderr"; exit 1 } }'
