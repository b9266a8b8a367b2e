#!/bin/bash
# The installed program, as a user gets it: `cmake --install` into a
# temporary prefix, the prefix then moved elsewhere (it must not care where
# it lies), the moved program run from another folder. Checks: --version; a
# render without --input plays the bundled clip from the moved prefix and
# writes a playable MP4 of exactly the frames asked for; the shipped presets
# are found there; the systemd unit names the prefix's program; the man page
# renders without a warning and has an entry for every option every command's
# --help lists; the bash completion completes commands, options, style names
# and parameter names as the program lists them.
# usage: tests/install_test.sh BUILD_DIR
set -u
build=$(cd "$1" && pwd) || exit 1
work=$(mktemp -d /tmp/cubism-install.XXXXXX) || exit 1
trap 'rm -rf "$work"' EXIT
failures=0
fail() { echo "FAIL: $*"; failures=$((failures + 1)); }

cmake --install "$build" --prefix "$work/stage" > "$work/install.log" 2>&1 || { cat "$work/install.log"; echo "FAIL: cmake --install"; exit 1; }
grep -qx "ExecStart=$work/stage/bin/cubism install --config /etc/cubism/installation.toml" \
  "$work/stage/lib/systemd/system/cubism.service" || fail "the systemd unit's ExecStart does not name $work/stage/bin/cubism"
mv "$work/stage" "$work/moved" || exit 1
prefix=$work/moved
cubism=$prefix/bin/cubism
for file in share/cubism/recordings/street-640x480.mp4 share/cubism/recordings/shards-street.json \
            share/cubism/presets share/doc/cubism/README.md share/doc/cubism/docs/guide.md \
            share/doc/cubism/docs/images share/doc/cubism/docs/installation.toml share/doc/cubism/docs/presets \
            share/man/man1/cubism.1 share/bash-completion/completions/cubism share/zsh/vendor-completions/_cubism; do
  [ -e "$prefix/$file" ] || fail "not installed: $file"
done

# From another folder, with no user config and no other data folder to fall back on.
mkdir -p "$work/elsewhere" "$work/config" "$work/no-data" && cd "$work/elsewhere" || exit 1
export XDG_CONFIG_HOME=$work/config XDG_DATA_DIRS=$work/no-data
unset CUBISM_RECORDINGS

"$cubism" --version > version.txt 2>&1 || fail "--version exited with $?"
grep -q '^cubism [0-9]' version.txt || fail "--version printed: $(cat version.txt)"

"$cubism" -v render --out x.mp4 --frames 10 > render.log 2>&1 || { cat render.log; fail "render exited with $?"; }
grep -qF "playing $prefix/share/cubism/recordings/street-640x480.mp4" render.log ||
  { cat render.log; fail "render without --input did not play the moved prefix's bundled clip"; }
frames=$(ffprobe -v error -count_frames -select_streams v:0 -show_entries stream=nb_read_frames -of csv=p=0 x.mp4)
[ "$frames" = 10 ] || fail "x.mp4 has '$frames' frames, not 10"


# The man page: renders without a warning; every option of every command has
# an entry (is named in the tag of a .TP paragraph).
man_page=$prefix/share/man/man1/cubism.1
if command -v groff > /dev/null; then
  warnings=$(groff -man -ww -z "$man_page" 2>&1)
  [ -z "$warnings" ] || fail "groff warns about the man page: $warnings"
else
  echo "note: no groff here, the man page is not rendered"
fi
awk 'tag { print } { tag = /^\.TP/ }' "$man_page" > man-entries.txt  # the entries' tags: the line after each .TP
commands=$("$cubism" --help | awk '/^[A-Za-z]/ { in_list = /^Subcommands:/; next } in_list && /^  [a-z]/ { print $1 }')
[ -n "$commands" ] || fail "cubism --help lists no commands"
for command in "" $commands; do
  "$cubism" $command --help > help.txt 2>&1
  if [ "$command" = render ]; then
    grep -qF "shipped presets in $prefix/share/cubism/presets" help.txt ||
      fail "the shipped presets are not found in the moved prefix: $(grep -- --presets help.txt)"
  fi
  options=$(awk '/^[A-Za-z]/ { in_list = /^Options:/; next }
      in_list && /^  -/ { n = split($1, names, ","); for (i = 1; i <= n; i++) print names[i] }' help.txt)
  [ -n "$options" ] || fail "cubism $command --help lists no options"
  for option in $options; do
    escaped=${option//-/\\-}
    grep -qE -- "$(printf '%s' "$escaped" | sed 's/\\/\\\\/g')([^A-Za-z0-9\\]|\\\\[^-]|$)" man-entries.txt ||
      fail "the man page has no entry for ${command:-cubism} $option"
  done
  [ -z "$command" ] || grep -qE "^\.(B|BR) $command( |$)" man-entries.txt || fail "the man page has no entry for the command $command"
done

# The bash completion, as bash calls it (COMP_WORDS, COMP_CWORD).
"$cubism" styles --json > styles.json || fail "styles --json exited with $?"
styles=$(python3 -c 'import json, sys; print(" ".join(e["name"] for e in json.load(sys.stdin) if e["kind"] == "style"))' < styles.json)
first_parameter=$(python3 -c 'import json, sys; print(json.load(sys.stdin)[0]["parameters"][0]["name"])' < styles.json)
complete() {
  bash --norc --noprofile -c '. "$1"; shift; COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1)); _cubism; echo "${COMPREPLY[*]}"' \
    completion "$prefix/share/bash-completion/completions/cubism" "$@"
}
[ "$(complete cubism ren)" = render ] || fail "cubism ren<TAB> gives '$(complete cubism ren)', not render"
[ "$(complete cubism render --style '')" = "$styles" ] ||
  fail "cubism render --style <TAB> gives '$(complete cubism render --style '')', not '$styles'"
[ "$(complete cubism live --style-b '')" = "$styles" ] || fail "cubism live --style-b <TAB> is not the styles"
[[ " $(complete cubism render --set '') " == *" $first_parameter= "* ]] ||
  fail "cubism render --set <TAB> does not offer $first_parameter="
[[ " $(complete cubism render --fr) " == *" --frames "* ]] || fail "cubism render --fr<TAB> does not offer --frames"
mkdir -p "$work/mappings/walls" && touch "$work/mappings/left.toml" "$work/mappings/notes.txt"
[ "$(cd "$work/mappings" && complete cubism live --mapping '')" = "walls left.toml" ] ||
  fail "cubism live --mapping <TAB> gives '$(cd "$work/mappings" && complete cubism live --mapping '')', not 'walls left.toml'"
if command -v zsh > /dev/null; then
  zsh -n "$prefix/share/zsh/vendor-completions/_cubism" || fail "the zsh completion does not parse"
fi

[ "$failures" = 0 ] && echo "install_test: all checks passed" && exit 0
exit 1
