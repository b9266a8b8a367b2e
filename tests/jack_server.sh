#!/bin/sh
# Starts or stops the JACK server the MIDI tests talk to: a user-space server
# on the dummy backend (no sound card, no realtime rights), under its own
# server name so a JACK the user runs is never touched (a name no client
# takes: a client named like its server removes the server's socket). ctest runs `start`
# as a fixture set-up and `stop` as its clean-up; the server is stopped by
# the pid `start` wrote.
# usage: tests/jack_server.sh start|stop PIDFILE
set -u
pidfile=$2
case $1 in
start)
  command -v jackd >/dev/null || { echo "jack_server.sh: jackd is not installed (package jackd2)" >&2; exit 1; }
  jackd --no-realtime -n "${JACK_DEFAULT_SERVER:-cubism-jack}" -d dummy -r 48000 -p 256 \
    >"$pidfile.log" 2>&1 &
  echo $! >"$pidfile"
  # Ready when a client can connect: jack_lsp is in jackd2's tools, else wait on the log.
  for _ in $(seq 100); do
    if ! kill -0 "$(cat "$pidfile")" 2>/dev/null; then
      echo "jack_server.sh: jackd exited:" >&2
      cat "$pidfile.log" >&2
      exit 1
    fi
    if command -v jack_lsp >/dev/null; then
      jack_lsp -s "${JACK_DEFAULT_SERVER:-cubism-jack}" >/dev/null 2>&1 && exit 0
    elif grep -q "dummy" "$pidfile.log" 2>/dev/null; then
      sleep 0.2
      exit 0
    fi
    sleep 0.1
  done
  echo "jack_server.sh: jackd did not become ready in 10 s" >&2
  exit 1
  ;;
stop)
  [ -f "$pidfile" ] || exit 0
  pid=$(cat "$pidfile")
  kill "$pid" 2>/dev/null
  for _ in $(seq 50); do
    kill -0 "$pid" 2>/dev/null || { rm -f "$pidfile"; exit 0; }
    sleep 0.1
  done
  kill -9 "$pid" 2>/dev/null
  rm -f "$pidfile"
  ;;
*)
  echo "usage: tests/jack_server.sh start|stop PIDFILE" >&2
  exit 2
  ;;
esac
