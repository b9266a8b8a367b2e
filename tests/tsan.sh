#!/bin/sh
# The ThreadSanitizer run (`make tsan`): the engine's and the live loop's
# tests, Ableton Link's and the audio layer's (its threads: Link's own, the
# sound callback's, the analysis), and the CLI's render and live commands,
# built with -fsanitize=thread in their own build folder, under one Xvfb
# for the window cases. Libraries the project does not build are
# suppressed (tests/tsan.supp says which and why). Exits non-zero when any run reports a race (or a lock-order
# inversion), crashes, or a CLI run fails; each run's output is kept in
# BUILD_DIR/tsan-logs/. A test's own assertions failing is listed but does
# not fail the run: TSan slows the code it instruments about tenfold, and
# the live tests' real-time assertions (a switch ready within its 2 s, the
# recorder keeping up at 50 fps) do not hold at that speed.
# usage: tests/tsan.sh [BUILD_DIR]   (default build-tsan)
set -u
build=${1:-build-tsan}
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root" || exit 1
tests="engine_switch_test video_cube_test time_base_test live_switch_test time_model_test load_replay_test record_input_test
  link_test audio_test"

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS="-fsanitize=thread -O1 -g" -DCMAKE_EXE_LINKER_FLAGS=-fsanitize=thread \
    -DCMAKE_SHARED_LINKER_FLAGS=-fsanitize=thread -DCMAKE_CXX_COMPILER_LAUNCHER=ccache || exit 1
fi
nice -n 19 cmake --build "$build" -j "${JOBS:-2}" --target $tests cubism || exit 1

. tests/xvfb.sh
start_xvfb /tmp/cubism-tsan-xvfb.log || exit 1
export LP_NUM_THREADS=1
# audio_test's JACK cases start a JACK server of their own (tests/jack_server.hpp), named after the test's pid.
unset JACK_DEFAULT_SERVER
export TSAN_OPTIONS="suppressions=$root/tests/tsan.supp halt_on_error=0 second_deadlock_stack=1 print_suppressions=1"

logs="$build/tsan-logs"
out=$(mktemp -d /tmp/cubism-tsan.XXXXXX)
mkdir -p "$logs"
failed=0
# run KIND NAME COMMAND...: runs it, keeps its output, counts its reports.
# KIND test: exit 1 (a failed assertion) is listed, not failed on; cli: any non-zero exit fails.
run() {
  kind=$1
  name=$2
  shift 2
  "$@" >"$logs/$name.log" 2>&1
  rc=$?
  reports=$(grep -c '^WARNING: ThreadSanitizer' "$logs/$name.log")
  suppressed=$(sed -n 's/^ThreadSanitizer: Matched \([0-9]*\) suppressions.*/\1/p' "$logs/$name.log")
  note=""
  [ "$kind" = test ] && [ "$rc" -eq 1 ] && [ "$reports" -eq 0 ] &&
    note=", assertions failed (not a race): $(grep -c '^\[  FAILED  \] [A-Za-z].*ms)$' "$logs/$name.log") tests"
  printf '%-20s exit %3d, %s reports, %s suppressed%s\n' "$name" "$rc" "$reports" "${suppressed:-0}" "$note"
  if [ "$reports" -ne 0 ]; then failed=1; fi
  if [ "$rc" -ne 0 ] && [ -z "$note" ]; then failed=1; fi
}

for t in $tests; do run test "$t" "$build/tests/$t"; done
run cli render "$build/cubism" render --input recordings/street-640x480.mp4 --style impressionist --frames 40 \
  --out "$out/render.mp4"
run cli render-analysis "$build/cubism" render --input recordings/street-640x480.mp4 --style impressionist --frames 40 \
  --show analysis --past 0 --lookahead 2 --fps 5 --out "$out/analysis.mp4"
run cli live-window "$build/cubism" live --input synth:ball --frames 120 --style voronoi --osc-port -1 --no-midi
rm -rf "$out"
[ "$failed" -eq 0 ] && echo "tsan: no reports" || echo "tsan: reports or failures: see $logs/" >&2
exit "$failed"
