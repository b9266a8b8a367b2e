#!/bin/sh
# The long soak (`make soak`, not in CI): FRAMES frames (200,000 unless told)
# of a 160x120 synthetic input through `cubism live`, as fast as the machine
# makes them (input and output at 1000 fps: the loop never waits on its
# pacer), cycling through every style with a switch every second, a preset
# recall between switches and an OSC flood of parameter changes all the
# while. Passes when the process ends with status 0 and, between a full
# style cycle after the warm-up and the last cycle before the end:
#   - its resident memory is flat within 2% (the peak over each cycle, so
#     the comparison is of like with like whatever style is showing),
#   - its open file descriptors and its threads are not more.
# Prints the figures (frames, fps, RSS, fds, threads) as it goes and at the end.
# usage: tests/soak.sh BUILD_DIR [FRAMES]
set -u
build=$1
frames=${2:-200000}
cubism="$build/cubism"
[ -x "$cubism" ] || { echo "soak: no $cubism (build it first)" >&2; exit 2; }
case "$frames" in ''|*[!0-9]*) echo "soak: FRAMES must be a whole number, not \"$frames\"" >&2; exit 2 ;; esac
[ "$frames" -ge 20000 ] || { echo "soak: FRAMES must be at least 20000 (a warm-up and two style cycles)" >&2; exit 2; }

work=$(mktemp -d /tmp/cubism-soak.XXXXXX)
xvfb="" show="" flood=""
cleanup() {
  [ -n "$flood" ] && kill "$flood" 2>/dev/null
  [ -n "$show" ] && kill "$show" 2>/dev/null
  [ -n "$xvfb" ] && kill "$xvfb" 2>/dev/null
  wait 2>/dev/null
  rm -rf "$work"
}
trap cleanup EXIT INT TERM

# A window needs a display: a virtual one unless there is one already.
if [ -z "${DISPLAY:-}" ]; then
  for n in $(seq 150 199); do
    if [ ! -e "/tmp/.X$n-lock" ] && [ ! -e "/tmp/.X11-unix/X$n" ]; then DISPLAY=":$n"; break; fi
  done
  [ -n "${DISPLAY:-}" ] || { echo "soak: no free X display number for Xvfb" >&2; exit 1; }
  Xvfb "$DISPLAY" -screen 0 640x480x24 -nolisten tcp -noreset >"$work/xvfb.log" 2>&1 &
  xvfb=$!
  for _ in $(seq 50); do [ -e "/tmp/.X11-unix/X${DISPLAY#:}" ] && break; sleep 0.1; done
  export DISPLAY
fi

# One preset a style, all named "soak", so a recall works whatever is showing.
styles="mosaic impressionist voronoi mondrian shards timeslice"
mkdir "$work/presets"
for style in $styles; do
  printf 'style = "%s"\nfade = 0.2\n\n[params]\n"post.saturation" = 1.2\n' "$style" >"$work/presets/soak-$style.toml"
done

port=$(python3 -c 'import socket; s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
"$cubism" live --input 'synth:ball?size=160x120&fps=1000' --fps 1000 --frames "$frames" --no-panel \
  --no-midi --no-hid --osc-port "$port" --presets "$work/presets" --heartbeat "$work/heartbeat" \
  --stats "$work/stats.json" >"$work/show.log" 2>&1 &
show=$!

# The flood: parameter changes as fast as one Python loop sends them (about
# a packet every 0.2 ms), a style switch every second through every style,
# a preset recall half a second after each, until the show ends.
python3 - "$port" "$show" $styles >"$work/flood.log" 2>&1 <<'EOF' &
import os, random, socket, struct, sys, time
port, pid, styles = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3:]
def pad(b): return b + b"\0" * (4 - len(b) % 4)
def osc(address, arg):
    if isinstance(arg, str): return pad(address.encode()) + pad(b",s") + pad(arg.encode())
    return pad(address.encode()) + pad(b",f") + struct.pack(">f", arg)
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
params = ["/cubism/mix/crossfade", "/cubism/post/saturation", "/cubism/mix/master"]
sent, switches, recalls, start = 0, 0, 0, time.monotonic()
next_switch, recalled = start + 1.0, True
while os.path.exists("/proc/%d" % pid):
    try:
        s.sendto(osc(random.choice(params), random.random()), ("127.0.0.1", port)); sent += 1
        now = time.monotonic()
        if now >= next_switch:
            s.sendto(osc("/cubism/style", styles[switches % len(styles)]), ("127.0.0.1", port))
            switches += 1; next_switch = now + 1.0; recalled = False
        elif not recalled and now >= next_switch - 0.5:
            s.sendto(osc("/cubism/preset", "soak-" + styles[(switches - 1) % len(styles)]), ("127.0.0.1", port))
            recalls += 1; recalled = True
    except OSError:
        pass
    time.sleep(0.0002)
print("sent %d packets, %d style switches, %d preset recalls" % (sent, switches, recalls))
EOF
flood=$!

presented() { sed -n 's/^frames \([0-9]*\) .*/\1/p' "$work/heartbeat" 2>/dev/null || true; }
rss_kib() { sed -n 's/^VmRSS:[[:space:]]*\([0-9]*\) kB/\1/p' "/proc/$show/status" 2>/dev/null || true; }
count() { ls "/proc/$show/$1" 2>/dev/null | wc -l; }

# Samples every second: the peak RSS and the most fds and threads over the
# first full style cycle after the warm-up (10% of the frames, at least
# 10,000) and over the last one (the last 7 seconds before 98% of the frames).
warm=$((frames / 10)); [ "$warm" -ge 10000 ] || warm=10000
near_end=$((frames * 98 / 100))
cycle=7
start_rss=0 start_fds=0 start_threads=0 start_samples=0 start_frames=""
history="$work/samples"; : >"$history"
while kill -0 "$show" 2>/dev/null; do
  sleep 1
  n=$(presented); [ -n "$n" ] || continue
  rss=$(rss_kib); [ -n "$rss" ] || continue
  fds=$(count fd); threads=$(count task)
  [ "$n" -ge "$near_end" ] && break
  echo "$n $rss $fds $threads" >>"$history"
  if [ "$n" -ge "$warm" ] && [ "$start_samples" -lt "$cycle" ]; then
    [ -n "$start_frames" ] || start_frames=$n
    [ "$rss" -gt "$start_rss" ] && start_rss=$rss
    [ "$fds" -gt "$start_fds" ] && start_fds=$fds
    [ "$threads" -gt "$start_threads" ] && start_threads=$threads
    start_samples=$((start_samples + 1))
    [ "$start_samples" -eq "$cycle" ] &&
      echo "soak: after warm-up (frames $start_frames..$n): peak RSS $start_rss KiB, $start_fds fds, $start_threads threads"
  fi
done
status=0
wait "$show" || status=$?
show=""
wait "$flood" 2>/dev/null || true
flood=""

[ "$start_samples" -eq "$cycle" ] || { echo "soak: FAIL: the show ended before a style cycle after the warm-up (status $status)"; cat "$work/show.log"; exit 1; }
tail -n "$cycle" "$history" >"$work/last"
end_rss=$(awk 'BEGIN { m = 0 } $2 > m { m = $2 } END { print m }' "$work/last")
end_fds=$(awk 'BEGIN { m = 0 } $3 > m { m = $3 } END { print m }' "$work/last")
end_threads=$(awk 'BEGIN { m = 0 } $4 > m { m = $4 } END { print m }' "$work/last")
end_from=$(head -n 1 "$work/last" | cut -d' ' -f1); end_to=$(tail -n 1 "$work/last" | cut -d' ' -f1)
echo "soak: at the end (frames $end_from..$end_to): peak RSS $end_rss KiB, $end_fds fds, $end_threads threads"
fps=$(python3 -c 'import json, sys; s = json.load(open(sys.argv[1])); print("%d frames out, %.0f fps end to end, %d switches, %d control events (%d bad, %d coalesced, %d dropped)" % (s["frames_out"], s["end_to_end_fps"], s["switches"], s["controls"]["events"], s["controls"]["bad"], s["controls"]["coalesced"], s["controls"]["dropped"]))' "$work/stats.json" 2>/dev/null || echo "no stats")
echo "soak: $fps"
echo "soak: flood: $(cat "$work/flood.log")"

failed=0
[ "$status" -eq 0 ] || { echo "soak: FAIL: cubism live ended with status $status"; tail -n 20 "$work/show.log"; failed=1; }
growth=$(awk -v a="$start_rss" -v b="$end_rss" 'BEGIN { printf "%.2f", (b - a) * 100.0 / a }')
awk -v a="$start_rss" -v b="$end_rss" 'BEGIN { exit !(b <= a * 1.02) }' ||
  { echo "soak: FAIL: resident memory grew ${growth}% (limit 2%)"; failed=1; }
[ "$end_fds" -le "$start_fds" ] || { echo "soak: FAIL: open files went from $start_fds to $end_fds"; failed=1; }
[ "$end_threads" -le "$start_threads" ] || { echo "soak: FAIL: threads went from $start_threads to $end_threads"; failed=1; }
[ "$failed" -eq 0 ] || exit 1
echo "soak: ok (RSS ${growth}%, fds $start_fds -> $end_fds, threads $start_threads -> $end_threads)"
