# An X server for the window tests, sourced (POSIX sh) by tests/run_suite.sh
# and tests/tsan.sh:   . tests/xvfb.sh && start_xvfb LOG_FILE
# start_xvfb starts Xvfb on a display number it picks itself (-displayfd: the
# server takes the first free one, so two runs side by side never share
# one), waits until it answers, exports DISPLAY, and stops that server when
# the sourcing script exits, whatever happens. It sets the script's EXIT,
# INT and TERM traps. Returns non-zero, with one line on stderr, when no
# server started within 10 s.
# -noreset: an X server resets when its last client leaves and refuses
# connections meanwhile; a window test that closed its windows and opened
# new ones at once, alone on the server, could not open the display.
start_xvfb() {
  xvfb_log=$1
  xvfb_display_file=$(mktemp /tmp/cubism-xvfb-display.XXXXXX) || return 1
  Xvfb -displayfd 3 -screen 0 1280x800x24 -nolisten tcp -noreset 3>"$xvfb_display_file" >"$xvfb_log" 2>&1 &
  xvfb_pid=$!
  trap 'kill $xvfb_pid 2>/dev/null; wait $xvfb_pid 2>/dev/null' EXIT INT TERM
  for _ in $(seq 100); do
    [ -s "$xvfb_display_file" ] && break
    kill -0 "$xvfb_pid" 2>/dev/null || break
    sleep 0.1
  done
  xvfb_display=$(cat "$xvfb_display_file")
  rm -f "$xvfb_display_file"
  if [ -z "$xvfb_display" ]; then
    echo "cubism: Xvfb did not start (see $xvfb_log)" >&2
    return 1
  fi
  export DISPLAY=":$xvfb_display"
}
