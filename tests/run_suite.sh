#!/bin/sh
# Runs the whole ctest suite with what it needs around it: an X server
# (Xvfb) for the window tests, stopped again at the end whatever happens.
# usage: tests/run_suite.sh BUILD_DIR [ctest arguments]
set -u
build=$1
shift
display=""
for n in $(seq 90 140); do
  if [ ! -e "/tmp/.X$n-lock" ] && [ ! -e "/tmp/.X11-unix/X$n" ]; then display=":$n"; break; fi
done
[ -n "$display" ] || { echo "cubism: no free X display number for Xvfb" >&2; exit 1; }
Xvfb "$display" -screen 0 1280x800x24 -nolisten tcp >/tmp/cubism-xvfb.log 2>&1 &
xvfb=$!
trap 'kill $xvfb 2>/dev/null; wait $xvfb 2>/dev/null' EXIT INT TERM
for _ in $(seq 50); do
  [ -e "/tmp/.X11-unix/X${display#:}" ] && break
  sleep 0.1
done
export DISPLAY="$display"
ctest --test-dir "$build" -j2 --output-on-failure "$@"
