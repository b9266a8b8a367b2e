#!/bin/sh
# The AddressSanitizer and UndefinedBehaviorSanitizer run (`make check`): the
# whole project built with -fsanitize=address,undefined in its own build
# folder (RelWithDebInfo at -O1, frame pointers kept, no recovery from
# undefined behaviour), then the test suite under one Xvfb (tests/run_suite.sh)
# and a short render of every style through the command line; and a build
# with every optional feature off (BUILD_DIR/minimal, not sanitized) run
# short. Reports from libraries the project does not build are suppressed
# (tests/sanitizer.supp says which and why). Exits non-zero on any sanitizer
# report, crash, failed test or failed render; the renders' output is kept in
# BUILD_DIR/check-logs/.
# usage: tests/check.sh [BUILD_DIR] [ctest arguments]   (default build-check)
set -u
build=${1:-build-check}
[ $# -gt 0 ] && shift
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root" || exit 1
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -O1 -g"

# Every executable gets a dlclose that does nothing (tests/sanitizer_dlclose.cpp
# says why), exported so that the libraries' calls reach it. Configured each
# time, so that a folder made by an older version of this script gets these flags.
mkdir -p "$build" || exit 1
keep_loaded="$(cd "$build" && pwd)/sanitizer_dlclose.o"
[ "$keep_loaded" -nt tests/sanitizer_dlclose.cpp ] || c++ -O1 -c tests/sanitizer_dlclose.cpp -o "$keep_loaded" || exit 1
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$flags" \
  -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined $keep_loaded -Wl,--export-dynamic-symbol=dlclose" \
  -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >/dev/null || exit 1
# The program and the test executables (not the benchmarks).
targets="cubism $(for t in tests/*_test.cpp; do basename "$t" .cpp; done)"
nice -n 19 cmake --build "$build" -j "${JOBS:-2}" --target $targets || exit 1

# A report is a failure: each sanitizer exits with its own status (86), so a
# report tells itself apart from a test's failed assertion (1) in the logs.
# Allocation stacks are unwound by frame pointers (ASan's fast unwinder; the
# project is built with them, the libraries mostly not, so a stack ends in
# the first library frame). The full unwinder (fast_unwind_on_malloc=0)
# cannot be used: it deadlocks in llvmpipe, whose LLVM JIT allocates while
# registering its code's unwind tables, and the unwinder then waits on the
# lock libgcc's unwinder already holds. Only leaks are suppressed
# (tests/sanitizer.supp, in LeakSanitizer's syntax): UBSan instruments only
# the code this build compiles, so every UBSan report is the project's.
# The interception of __tls_get_addr is off (intercept_tls_get_addr=0): GCC
# 12's runtime takes a dynamic TLS block that a malloc happened to place at
# a page offset of 16 for a pre-2.25 glibc header and reads its bounds from
# the words before it, and the leak check's tracer then dies on them
# ("Tracer caught signal 11", no leak reported: a test passed, then failed at
# exit, seldom and at random). Without it the dynamic TLS of the libraries
# (Mesa's) is not scanned as a root; no leak report has come from that.
supp="$root/tests/sanitizer.supp"
export ASAN_OPTIONS="exitcode=86 detect_leaks=1 check_initialization_order=1 strict_init_order=1 detect_stack_use_after_return=0 intercept_tls_get_addr=0"
export LSAN_OPTIONS="suppressions=$supp print_suppressions=1 exitcode=86 intercept_tls_get_addr=0"
export UBSAN_OPTIONS="print_stacktrace=1 halt_on_error=1 exitcode=86"
export LP_NUM_THREADS=1

failed=0
tests/run_suite.sh "$build" "$@" || failed=1

# One short render of every style, as a user runs it.
logs="$build/check-logs"
out=$(mktemp -d /tmp/cubism-check.XXXXXX)
mkdir -p "$logs"
styles=$("$build/cubism" styles --json | python3 -c \
  'import json, sys; print(" ".join(s["name"] for s in json.load(sys.stdin) if s["kind"] == "style"))')
[ -n "$styles" ] || { echo "check: cubism styles --json listed no style" >&2; failed=1; }
for style in $styles; do
  "$build/cubism" render --input recordings/testsrc-320x240.mp4 --style "$style" --frames 20 \
    --out "$out/$style.mp4" >"$logs/render-$style.log" 2>&1
  rc=$?
  reports=$(grep -c -e '^==[0-9]*==ERROR: ' -e 'runtime error: ' "$logs/render-$style.log")
  printf 'render %-14s exit %3d, %s reports\n' "$style" "$rc" "$reports"
  if [ "$rc" -ne 0 ] || [ "$reports" -ne 0 ]; then failed=1; fi
done

# The default build has every optional feature (CI's is this one): --version says so.
case "$("$build/cubism" --version 2>&1)" in
  *"features: libcamera v4l2 jack hid osc link"*) ;;
  *) echo "check: cubism --version does not list every feature: $("$build/cubism" --version 2>&1)" >&2; failed=1 ;;
esac

# The build with every optional feature off (CUBISM_WITH_*=OFF, as for a
# render server), in a folder of its own: configured without their packages,
# the program alone built (Debug at -O0, no debug info: the quickest to
# compile; it is run, not measured), then asked what it is, made to render
# a synthetic clip, and refused a camera it has no library for (status 2).
minimal="$build/minimal"
minimal_log="$logs/minimal.log"
minimal_failed=0
minimal_fails() { echo "check: the build with every CUBISM_WITH_* off: $1" >&2; minimal_failed=1; failed=1; }
if cmake -S . -B "$minimal" -G Ninja -DCMAKE_BUILD_TYPE=Debug -DCMAKE_CXX_FLAGS_DEBUG=-O0 \
     -DCUBISM_WITH_LIBCAMERA=OFF -DCUBISM_WITH_V4L2=OFF -DCUBISM_WITH_JACK=OFF -DCUBISM_WITH_HID=OFF \
     -DCUBISM_WITH_OSC=OFF -DCMAKE_CXX_COMPILER_LAUNCHER=ccache >"$minimal_log" 2>&1 &&
   nice -n 19 cmake --build "$minimal" -j "${JOBS:-2}" --target cubism >>"$minimal_log" 2>&1; then
  version=$("$minimal/cubism" --version 2>&1)
  case "$version" in
    *"without: libcamera v4l2 jack hid osc"*) ;;
    *) minimal_fails "--version does not list the features left out: $version" ;;
  esac
  "$minimal/cubism" render --input "synth:ball?frames=20&size=160x120" --frames 10 --out "$out/minimal.mp4" \
    >>"$minimal_log" 2>&1 && [ -s "$out/minimal.mp4" ] || minimal_fails "a synthetic render failed (see $minimal_log)"
  refused=$("$minimal/cubism" render --input libcamera:0 --frames 10 --out "$out/camera.mp4" 2>&1)
  rc=$?
  case "$refused" in
    *"this cubism was built without libcamera (CUBISM_WITH_LIBCAMERA=OFF)"*) [ "$rc" -eq 2 ] || minimal_fails "libcamera:0: exit $rc, not 2" ;;
    *) minimal_fails "libcamera:0 not refused with the line expected (exit $rc): $refused" ;;
  esac
  printf 'minimal build (every CUBISM_WITH_* off): --version, a render, libcamera refused: %s\n' \
    "$([ "$minimal_failed" -eq 0 ] && echo passed || echo failed)"
else
  minimal_fails "configure or build failed (see $minimal_log)"
fi
rm -rf "$out"
[ "$failed" -eq 0 ] && echo "check: no reports, every test and render passed" ||
  echo "check: reports or failures: see the output above and $logs/" >&2
exit "$failed"
