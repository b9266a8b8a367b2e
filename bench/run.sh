#!/bin/sh
# Runs every benchmark. usage: bench/run.sh BUILD_DIR [WxH]
# The size is the output size of the end-to-end cases (input: the bundled
# 640x480 recording), so the same run at 1920x1080 measures a GPU machine.
# Results: BUILD_DIR/bench/results-WxH.json (end to end), stages.json, and
# controls-, installation- and outputs-WxH.json, switch.json, audio.json, audio-live.json, mapping.json and stream.json.
set -eu
build=$1
size=${2:-640x480}
# The stages' 1280x720 case: the bundled street clip scaled up, made once.
large="$build/bench/street-1280x720.mp4"
[ -f "$large" ] || ffmpeg -loglevel error -y -i "$(dirname "$0")/../recordings/street-640x480.mp4" \
  -vf scale=1280:720 -c:v libx264 -crf 18 -pix_fmt yuv420p "$large"
echo "== stages (CPU, Google Benchmark)"
"$build/bench/stages_bench" --benchmark_min_time=0.2 --benchmark_out="$build/bench/stages.json" \
  --benchmark_out_format=json
echo
echo "== end to end ($size)"
"$build/bench/end_to_end_bench" --size "$size" --json "$build/bench/results-$size.json"
echo
echo "== controls ($size): panel cost, control latency"
LP_NUM_THREADS=2 "$build/bench/controls_bench" --size "$size" --json "$build/bench/controls-$size.json"
echo
echo "== installation ($size): scene changes"
"$build/bench/installation_bench" --size "$size" --json "$build/bench/installation-$size.json"
echo
echo "== outputs ($size): the frame loop's cost of the recorder and v4l2, through the output set and synchronously"
LP_NUM_THREADS=2 "$build/bench/output_bench" --size "$size" --fps 25 --json "$build/bench/outputs-$size.json"
echo
echo "== style switches (live, 640x480 street): request to ready for each ordered pair"
"$build/bench/switch_bench" --benchmark_out="$build/bench/switch.json" --benchmark_out_format=json
echo
echo "== audio analysis (CPU): one 512-sample block (10.7 ms at 48 kHz) through level, bands, onset and tempo"
"$build/bench/audio_bench" --benchmark_min_time=0.2 --benchmark_out="$build/bench/audio.json" --benchmark_out_format=json
echo
echo "== sound in, live (640x480 synth, 30 fps): the frame loop's interval with --audio-in jack --tempo audio and without"
"$build/bench/audio_live_bench" --json "$build/bench/audio-live.json"
echo
echo "== output mapping (1920x1080): the pass, identity vs docs/mapping.toml vs a 16x9 bezier mesh"
LP_NUM_THREADS=2 "$build/bench/mapping_bench" --size 1920x1080 --benchmark_out="$build/bench/mapping.json" --benchmark_out_format=json
echo "== network video (loopback): --stream-out's latency, its cost on the frame loop, a frame through a show"
LP_NUM_THREADS=2 "$build/bench/stream_bench" --json "$build/bench/stream.json"
