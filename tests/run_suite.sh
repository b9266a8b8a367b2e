#!/bin/sh
# Runs the whole ctest suite with what it needs around it: an X server
# (Xvfb, tests/xvfb.sh) for the window tests, stopped again at the end
# whatever happens.
# usage: tests/run_suite.sh BUILD_DIR [ctest arguments]
set -u
build=$1
shift
. "$(dirname "$0")/xvfb.sh"
start_xvfb /tmp/cubism-xvfb.log || exit 1
ctest --test-dir "$build" -j2 --output-on-failure "$@"
