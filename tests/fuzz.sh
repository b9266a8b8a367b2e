#!/bin/sh
# The fuzz run (`make fuzz`): each parser's libFuzzer target (tests/fuzz/),
# built with clang and -fsanitize=fuzzer,address,undefined in its own build
# folder, first replays its committed crash inputs (tests/fuzz/crashes/TARGET/,
# each a bug once found: the regression run), then fuzzes for SECONDS from
# its seed corpus (tests/fuzz/corpus/TARGET/). What it finds new is kept in
# BUILD_DIR/fuzz-corpus/TARGET/ (for the next run); a crash's input is saved
# as BUILD_DIR/fuzz-artifacts/TARGET-crash-*. Prints executions, exec/s and
# coverage per target; exits non-zero when any target crashes (a sanitizer
# report, an exception, a broken promise, a leak, a timeout or running out of memory).
# usage: tests/fuzz.sh [BUILD_DIR] [SECONDS] [TARGET...]   (default build-fuzz, 10 s, every target)
set -u
build=${1:-build-fuzz}
seconds=${2:-10}
[ $# -gt 0 ] && shift
[ $# -gt 0 ] && shift
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root" || exit 1
targets=${*:-"shard_set control_log bindings presets install_config frame_times input_uri midi osc hid"}

if [ ! -f "$build/CMakeCache.txt" ]; then
  cxx=$(command -v clang++ || command -v clang++-14) || { echo "fuzz: needs clang++ (Debian's clang)" >&2; exit 1; }
  flags="-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer -O1 -g"
  cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$cxx" \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$flags" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCUBISM_FUZZ=ON -DCMAKE_CXX_COMPILER_LAUNCHER=ccache || exit 1
fi
executables=""
for t in $targets; do executables="$executables fuzz_$t"; done
nice -n 19 cmake --build "$build" -j "${JOBS:-2}" --target $executables || exit 1

supp="$root/tests/sanitizer.supp"
export ASAN_OPTIONS="detect_leaks=1 check_initialization_order=1"
export LSAN_OPTIONS="suppressions=$supp print_suppressions=0"
# (sanitizer.supp holds leak suppressions only: UBSan refuses a file with them.)
export UBSAN_OPTIONS="print_stacktrace=1 halt_on_error=1"
logs="$build/fuzz-logs"
mkdir -p "$logs" "$build/fuzz-artifacts"
failed=0
printf '%-15s %12s %9s %6s %7s  %s\n' target executions exec/s cov corpus result
for t in $targets; do
  binary="$build/tests/fuzz/fuzz_$t"
  result=ok
  crashes="tests/fuzz/crashes/$t"
  again=""
  for input in "$crashes"/*; do
    [ -f "$input" ] || continue
    name=$(basename "$input")
    "$binary" "$input" >"$logs/$t-regression-$name.log" 2>&1 || again="$again $name"
  done
  if [ -n "$again" ]; then
    result="committed crash inputs crash again:$again (see $logs/$t-regression-*.log);"
    failed=1
  fi
  corpus="$build/fuzz-corpus/$t"
  mkdir -p "$corpus"
  # -timeout: one input taking over 10 s is a hang; -rss_limit_mb: over 2 GB is a leak or a bomb.
  # -seed: the same mutations each run (CI's short runs repeat); FUZZ_SEED=0 for a random hunt.
  "$binary" -max_total_time="$seconds" -seed="${FUZZ_SEED:-1}" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    -artifact_prefix="$build/fuzz-artifacts/$t-" "$corpus" "tests/fuzz/corpus/$t" >"$logs/$t.log" 2>&1
  rc=$?
  if [ "$rc" -ne 0 ]; then
    [ "$result" = ok ] && result="" || result="$result "
    result="${result}crashed (exit $rc): $(grep -m1 -e 'ERROR: ' -e 'runtime error' -e '^fuzz: ' -e 'uncaught' "$logs/$t.log" | cut -c1-160), input $(sed -n 's/.*Test unit written to \(.*\)/\1/p' "$logs/$t.log" | tail -1)"
    failed=1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$logs/$t.log" | tail -1)
  speed=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$logs/$t.log" | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$logs/$t.log" | tail -1 | cut -d' ' -f2)
  printf '%-15s %12s %9s %6s %7s  %s\n' "$t" "${runs:--}" "${speed:--}" "${cov:--}" "$(ls "$corpus" | wc -l)" "$result"
done
[ "$failed" -eq 0 ] && echo "fuzz: no crashes" || echo "fuzz: crashes: see $logs/ and $build/fuzz-artifacts/" >&2
exit "$failed"
