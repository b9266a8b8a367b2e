#!/usr/bin/python3
"""Every command line of README.md, docs/guide.md and docs/formats.md, run.

The lines are taken from the documents themselves: in fenced code blocks,
each line that starts with `cubism `, `build/cubism `, `$ cubism` or
`make` (a trailing backslash joins the next line), and the inline code
spans that start with `cubism`. Each is checked, then run short:

- Checked, every line (those excluded from the run too): each option it
  names is one the program's `--help` lists for that subcommand (or the
  program's own), its subcommand is one the program has, and a `make`
  line's target and variables are the Makefile's.
- Run, in a folder of its own under a temporary one (never in the source
  tree): the files a line names are there as copies (recordings/, docs/,
  clip.mp4, song.wav, ...: FIXTURES below), `render` and `live` take at
  most MAX_FRAMES frames at SMALL_SIZE, `live` draws under the X server
  of $DISPLAY (or an Xvfb of its own), OSC and OSCQuery on free ports, no
  JACK server (MIDI and sound in wait or go without), Ableton Link off
  the network. Each must exit 0, or, for a line that needs a device
  (DEVICE_LINES), 2 with one line saying why.
- Not run (EXCLUDED, with the reason): lines that need root, rewrite
  committed files, or take minutes.

It also holds what the docs show of the program's output against it: in
docs/formats.md the `styles --json` listing (each section and parameter
shown is what the program prints), the devices listing's keys, the stats
example's keys, and the control-log examples (`render --controls` reads
them); in docs/guide.md, what `live` without a display does.

About 40 s of CPU time in all; run PARALLEL (2) lines at a time, or
$CUBISM_DOCS_TEST_JOBS.

usage: docs_commands_test.py [--checks-only] CUBISM_BINARY SOURCE_DIR
--checks-only: the checks of options and examples, no line run (for a
sanitizer build, where every line would take minutes; `make check` renders
every style under the sanitizers by itself).
Prints each line with its status and time; exits 1 if any check failed.
"""

import concurrent.futures
import json
import os
import re
import shlex
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import wave
import math
import struct

DOCS = ["README.md", "docs/guide.md", "docs/formats.md"]
MAX_FRAMES = 3          # render / live: at most this many output frames
SMALL_SIZE = "160x120"  # render / live: the output size (the bundled clips are 4:3)
INSTALL_FRAMES = 4      # install: this many frames, unpaced, windowed
COMMAND_TIMEOUT_S = 120  # a line that takes longer failed (a hang)
PARALLEL = int(os.environ.get("CUBISM_DOCS_TEST_JOBS", "2"))
# The bundled recordings the docs' lines play (the deck's too), scaled down in the fixtures.
SCALED_RECORDINGS = ["street-640x480.mp4", "mandelbrot-640x480.mp4", "testsrc-320x240.mp4"]

# Lines not run, each with why (matched on the line as written, its comment
# dropped, spaces collapsed). Their options and make targets are still checked.
EXCLUDED = {
    "cubism render": "a mention of the subcommand in the text, not a command line",
    "cubism live": "a mention of the subcommand in the text (the line `cubism` runs it)",
}
# `make` lines are not run, by their target, whatever variables they set. Their targets and variables
# are still checked against the Makefile.
EXCLUDED_MAKE_TARGETS = {
    "demo": "renders every style on the bundled clips (minutes; tested by the demo's own test)",
    "test": "the whole suite, this test among it",
    "bench": "the benchmarks (minutes)",
    "golden": "rewrites the committed golden images",
    "recordings": "rewrites the committed recordings/",
    "tsan": "builds and runs the suite under ThreadSanitizer (many minutes)",
    "soak": "200,000 frames (many minutes)",
    "check": "builds and runs the suite under AddressSanitizer (many minutes)",
    "fuzz": "builds and runs the fuzzers (minutes)",
    "install": "installs into a prefix (root for the default one; tested by the installation's own test)",
    "deb": "builds a Debian package (minutes; tested by the package's own test)",
}

# Lines that need a device this machine does not have (a camera, a monitor
# beyond the first, a v4l2loopback output): run, and expected to stop at
# start with status 2 and one line naming what is missing. Skipped where the
# device is there after all (then they would be a live show on it).
DEVICE_LINES = {
    "cubism live --input v4l2:/dev/video0 --input clip.mp4 --input synth:ball --quantize beat": "/dev/video0",
    "cubism live --input v4l2:/dev/video0 --record-output show.mkv --v4l2-out /dev/video10": "/dev/video0",
    "cubism live --deck docs/deck.toml --control-monitor 1 --fullscreen --monitor 0": "a second monitor",
}

# A placeholder of the docs, replaced by one value it stands for; an optional word in
# brackets (`[STYLE]`, `[--json]`) is run as given.
PLACEHOLDERS = {"STYLE": "mosaic", "PRESET": "paper-joiner", "FILE": "site.toml", "COMMAND": "render"}


def placeholder(word):
    if len(word) > 2 and word.startswith("[") and word.endswith("]"):
        word = word[1:-1]
    return PLACEHOLDERS.get(word, word)

# Options named in the docs' inline code that belong to other programs (none now), with whose they are.
FOREIGN_OPTIONS = {
}


def say(line):
    print(line, flush=True)


# ---------------------------------------------------------------------------
# Extraction


def strip_comment(line):
    """The line without a trailing `# comment` (a # after whitespace, outside quotes)."""
    quote = None
    for i, c in enumerate(line):
        if quote:
            if c == quote:
                quote = None
        elif c in "'\"":
            quote = c
        elif c == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i].rstrip()
    return line.rstrip()


COMMAND_START = re.compile(r"^(\$ )?(build/)?cubism(\s|$)|^make(\s|$)")


def extract(source_dir):
    """[(doc, line_number, command)] of every command line of the docs."""
    found = []
    for doc in DOCS:
        lines = open(os.path.join(source_dir, doc), encoding="utf-8").read().split("\n")
        in_fence = False
        prose = []  # the text outside fences, for inline spans, with line numbers kept
        i = 0
        while i < len(lines):
            line = lines[i]
            if line.strip().startswith("```"):
                in_fence = not in_fence
                prose.append("")
                i += 1
                continue
            if not in_fence:
                prose.append(line)
                i += 1
                continue
            prose.append("")
            text = line.strip()
            if COMMAND_START.match(text):
                start = i
                while text.endswith("\\") and i + 1 < len(lines):
                    i += 1
                    prose.append("")
                    text = text[:-1].rstrip() + " " + lines[i].strip()
                found.append((doc, start + 1, normalise(strip_comment(text))))
            i += 1
        joined = "\n".join(prose)
        for m in re.finditer(r"`((?:build/)?cubism(?:\s[^`]*)?)`", joined):
            text = normalise(m.group(1))
            if text == "cubism":
                continue  # the program's name
            found.append((doc, joined.count("\n", 0, m.start()) + 1, text))
    return found


def normalise(text):
    text = re.sub(r"\s+", " ", text).strip()
    text = re.sub(r"^\$ ", "", text)
    return re.sub(r"^build/cubism", "cubism", text)


def expand(command):
    """A doc line as the lines it stands for: `[--json]` is one without and one with."""
    m = re.search(r"\[(--[\w-]+)\]", command)
    if not m:
        return [command]
    return expand(command[: m.start()].rstrip() + command[m.end():]) + expand(
        command[: m.start()] + m.group(1) + command[m.end():])


# ---------------------------------------------------------------------------
# What the program has


class Program:
    def __init__(self, binary):
        self.binary = binary
        top = self.help([])
        self.global_options = self.options_of(top)
        self.subcommands = []
        in_list = False
        for line in top.split("\n"):
            if line.startswith("Subcommands:"):
                in_list = True
            elif in_list:
                m = re.match(r"^\s+([a-z][\w-]*)\s", line)
                if m:
                    self.subcommands.append(m.group(1))
        with concurrent.futures.ThreadPoolExecutor(PARALLEL) as pool:
            helps = list(pool.map(lambda sub: self.help([sub]), self.subcommands))
        self.options = {sub: self.options_of(text) for sub, text in zip(self.subcommands, helps)}

    def help(self, args):
        done = subprocess.run([self.binary] + args + ["--help"], capture_output=True, text=True, timeout=60)
        return done.stdout

    @staticmethod
    def options_of(help_text):
        names = set()
        for line in help_text.split("\n"):
            m = re.match(r"^\s+(-[\w,-]+)", line)
            if m:
                names.update(n for n in m.group(1).split(",") if n.startswith("-"))
        return names


def subcommand_of(words, program):
    """(the subcommand a cubism line runs, the index of its word or None): `live` without one."""
    if any(w in ("-h", "--help", "-V", "--version") for w in words[1:2]):
        return ("", None)  # `cubism --version`, `cubism --help`: the program's own
    for i, w in enumerate(words[1:], 1):
        if w.startswith("-"):
            if w.split("=", 1)[0] in program.global_options:
                continue  # -v, -q, --version ... before the subcommand
            return ("live", None)  # a live option: `cubism --input ...` is `cubism live --input ...`
        return (w, i)
    return ("live", None)


def check_line(command, program, makefile):
    """What is wrong with the options and subcommand a line names ("" if nothing)."""
    words = shlex.split(command)
    if words[0] == "make":
        problems = []
        for w in words[1:]:
            if "=" in w:
                var = w.split("=", 1)[0]
                if not re.search(r"^%s\s*[?:]?=" % re.escape(var), makefile, re.M):
                    problems.append("the Makefile has no variable " + var)
            elif not re.search(r"^%s:" % re.escape(w), makefile, re.M):
                problems.append("the Makefile has no target " + w)
        return "; ".join(problems)
    sub, at = subcommand_of(words, program)
    if at is not None and sub not in program.subcommands:
        return "cubism has no subcommand %r (it has %s)" % (sub, ", ".join(program.subcommands))
    known = program.options.get(sub, set()) | program.global_options
    unknown = []
    for w in words[1:]:
        if re.match(r"^--?[A-Za-z]", w):
            name = w.split("=", 1)[0]
            if name not in known:
                unknown.append(name)
    if unknown:
        return "%s has no option %s" % (("cubism " + sub).strip(), ", ".join(unknown))
    return ""


def check_inline_options(source_dir, program):
    """Options in the docs' inline code (`live --record-input perf.mkv`, `--wait-camera`) the program lacks."""
    everything = set(program.global_options)
    for names in program.options.values():
        everything |= names
    problems = []
    for doc in DOCS:
        text = open(os.path.join(source_dir, doc), encoding="utf-8").read()
        text = re.sub(r"```.*?```", lambda m: "\n" * m.group(0).count("\n"), text, flags=re.S)
        for m in re.finditer(r"`([^`\n]*)`", text):
            span = m.group(1)
            line = text.count("\n", 0, m.start()) + 1
            first = span.split(" ", 1)[0]
            for name in re.findall(r"(?<![\w-])(--[a-z][a-z0-9-]*)", span):
                if name in FOREIGN_OPTIONS:
                    continue
                if first in program.subcommands:
                    if name not in program.options[first] | program.global_options:
                        problems.append("%s:%d: `%s`: %s has no option %s" % (doc, line, span, first, name))
                elif name not in everything:
                    problems.append("%s:%d: `%s`: no subcommand has the option %s" % (doc, line, span, name))
    return problems


# ---------------------------------------------------------------------------
# Running


def option_value_index(words, name):
    for i, w in enumerate(words):
        if w == name and i + 1 < len(words):
            return i + 1
    return None


def runnable(command, program):
    """The argument list a doc line runs as, made short and kept off the network and the source tree."""
    words = [placeholder(w) for w in shlex.split(command)]
    words[0] = program.binary
    sub, at = subcommand_of(words, program)
    if sub == "":
        return words
    if at is None:  # `cubism` alone is `cubism live`
        words.insert(1, "live")
    if sub == "live" and "--input" not in words and "--deck" not in words:
        # The default input, a bundled recording looped where there is no camera, as the fixtures' small copy.
        words += ["--input", "recordings/street-640x480.mp4", "--loop"]
    if sub in ("render", "live"):
        i = option_value_index(words, "--frames")
        if i is None:
            words += ["--frames", str(MAX_FRAMES)]
        elif int(words[i]) > MAX_FRAMES:
            words[i] = str(MAX_FRAMES)
        i = option_value_index(words, "--size")
        if i is None:
            words += ["--size", SMALL_SIZE]
        else:
            words[i] = SMALL_SIZE
    if sub == "live":
        for name in ("--osc-port", "--oscquery-port"):  # free ports: never another test's
            i = option_value_index(words, name)
            if i is None:
                words += [name, "0"]
            else:
                words[i] = "0"
    if sub == "install" and "--check" not in words:
        words += ["--windowed", "--unpaced", "--frames", str(INSTALL_FRAMES)]
    return words


def one_error_line(stderr):
    """The lines of stderr that are not warnings (what a refusal says)."""
    return [l for l in stderr.split("\n") if l.strip() and not re.match(r"^cubism: (warning|info|debug):", l)]


def make_fixtures(folder, source_dir, binary, env):
    """The files the docs' lines name, as copies, in `folder`."""
    # The bundled recordings, their first 2 s scaled to SMALL_SIZE, under their own names (where ffmpeg is
    # there; a line plays a few frames, a transport decodes its clip whole):
    # a line takes a fraction of the time, and a file it names is there as it would be in the source tree.
    shutil.copytree(os.path.join(source_dir, "recordings"), os.path.join(folder, "recordings"))
    if shutil.which("ffmpeg"):
        width, height = SMALL_SIZE.split("x")

        def scale(name):
            path = os.path.join(folder, "recordings", name)
            subprocess.run(["ffmpeg", "-loglevel", "error", "-y", "-i", path, "-t", "2", "-vf",
                            "scale=%s:%s" % (width, height), "-c:v", "libx264", "-preset", "ultrafast",
                            "-pix_fmt", "yuv420p", path + ".small.mp4"], check=True, timeout=120)
            os.replace(path + ".small.mp4", path)

        with concurrent.futures.ThreadPoolExecutor(PARALLEL) as pool:
            list(pool.map(scale, SCALED_RECORDINGS))
    os.mkdir(os.path.join(folder, "docs"))
    for name in os.listdir(os.path.join(source_dir, "docs")):
        path = os.path.join(source_dir, "docs", name)
        if os.path.isfile(path) and not name.endswith(".md"):
            shutil.copy(path, os.path.join(folder, "docs"))
        elif os.path.isdir(path) and name != "images":
            shutil.copytree(path, os.path.join(folder, "docs", name))
    shutil.copy(os.path.join(folder, "recordings", "testsrc-320x240.mp4"), os.path.join(folder, "clip.mp4"))
    # Two seconds of a kick at 120 BPM over a low tone.
    rate = 48000
    with wave.open(os.path.join(folder, "song.wav"), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(rate)
        samples = []
        for n in range(2 * rate):
            t = n / rate
            kick = math.exp(-(t % 0.5) * 30) * math.sin(2 * math.pi * 60 * t)
            samples.append(int(12000 * (0.3 * math.sin(2 * math.pi * 110 * t) + kick)))
        w.writeframes(struct.pack("<%dh" % len(samples), *samples))
    if shutil.which("ffmpeg"):
        subprocess.run(["ffmpeg", "-loglevel", "error", "-y", "-i", os.path.join(folder, "song.wav"),
                        os.path.join(folder, "song.flac")], check=True, timeout=60)
    else:  # FFmpeg's libraries read a WAV whatever its name
        shutil.copy(os.path.join(folder, "song.wav"), os.path.join(folder, "song.flac"))
    with open(os.path.join(folder, "music.toml"), "w") as f:  # the guide's music.toml: the bass grows the tiles
        f.write('[[binding]]\naudio = "low"\nparam = "mosaic.zoom"\n')
    with open(os.path.join(folder, "show.jsonl"), "w") as f:  # a deck's show: input 1 at t 2, input 2 at t 4
        f.write('{"t": 2.0, "source": "action", "action": "input", "target": "1"}\n'
                '{"t": 4.0, "source": "action", "action": "input", "target": "2"}\n')
    # The installation example, small, its files in the run's folder.
    site = open(os.path.join(source_dir, "docs", "installation.toml"), encoding="utf-8").read()
    site = site.replace('"../recordings/', '"recordings/').replace('presets = "presets"', 'presets = "docs/presets"')
    site = re.sub(r'^heartbeat = "[^"]*"', 'heartbeat = "heartbeat"', site, flags=re.M)
    site = re.sub(r'^file = "[^"]*"', 'file = "installation.log"', site, flags=re.M)
    site = re.sub(r'^size = "[^"]*"', 'size = "%s"' % SMALL_SIZE, site, flags=re.M)
    with open(os.path.join(folder, "site.toml"), "w") as f:
        f.write(site)
    # A performance to take home (README: `live --record-input perf.mkv --record-controls perf.jsonl`).
    done = subprocess.run([binary, "live", "--input", "clip.mp4", "--frames", "6", "--size", SMALL_SIZE,
                           "--osc-port", "0", "--oscquery-port", "0",
                           "--record-input", "perf.mkv", "--record-controls", "perf.jsonl"],
                          cwd=folder, env=env, capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S)
    if done.returncode != 0:
        raise RuntimeError("recording the performance failed (%d): %s" % (done.returncode, done.stderr.strip()))


def run_one(job, program, fixtures, env):
    index, command, expect_device = job
    folder = os.path.join(os.path.dirname(fixtures), "run-%02d" % index)
    os.mkdir(folder)
    for name in os.listdir(fixtures):
        os.symlink(os.path.join(fixtures, name), os.path.join(folder, name))
    words = runnable(command, program)
    start = time.monotonic()
    try:
        done = subprocess.run(words, cwd=folder, env=env, capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S)
        rc, stderr = done.returncode, done.stderr
    except subprocess.TimeoutExpired:
        rc, stderr = None, "timed out after %d s" % COMMAND_TIMEOUT_S
    seconds = time.monotonic() - start
    problem = ""
    if rc is None:
        problem = stderr
    elif expect_device:
        errors = one_error_line(stderr)
        if rc != 2 or len(errors) != 1:
            problem = "expected status 2 and one line (no %s), got %s and %d lines" % (expect_device, rc, len(errors))
    elif rc != 0:
        problem = "status %d" % rc
    if problem and rc is not None:
        problem += ": " + " | ".join(stderr.strip().split("\n")[-3:])
    return (command, " ".join(shlex.quote(w) for w in words[1:]), rc, seconds, problem)


def start_xvfb():
    """An X server of our own when there is none: (process, display)."""
    read_end, write_end = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write_end), "-screen", "0", "1280x800x24",
                               "-nolisten", "tcp", "-noreset"], pass_fds=(write_end,),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_end)
    number = os.read(read_end, 32).decode().strip()
    os.close(read_end)
    # It says its number before it takes connections: wait until one is taken.
    for _ in range(100):
        try:
            with socket.socket(socket.AF_UNIX) as probe:
                probe.connect("/tmp/.X11-unix/X" + number)
            time.sleep(0.5)
            return server, ":" + number
        except OSError:
            time.sleep(0.1)
    server.kill()
    raise RuntimeError("Xvfb did not start")


# ---------------------------------------------------------------------------
# The examples of docs/formats.md held against the program


def fenced_after(text, heading, language):
    """The first fenced block of `language` after a heading line starting with `heading`."""
    at = text.find("\n" + heading)
    if at < 0:
        return None
    m = re.compile(r"```%s\n(.*?)```" % language, re.S).search(text, at)
    return m.group(1) if m else None


def section_of(text, heading):
    at = text.find("\n" + heading)
    if at < 0:
        return ""
    end = text.find("\n## ", at + 1)
    return text[at: end if end >= 0 else len(text)]


def check_format_examples(source_dir, program, env, folder):
    problems = []
    formats = open(os.path.join(source_dir, "docs", "formats.md"), encoding="utf-8").read()
    # The styles listing: every section and parameter shown is the program's, as it prints it.
    example = fenced_after(formats, "## Styles listing", "json")
    real = json.loads(subprocess.run([program.binary, "styles", "--json"], capture_output=True, text=True,
                                     env=env, timeout=60).stdout)
    if example is None:
        problems.append("formats.md: no styles --json example")
    else:
        by_name = {s["name"]: s for s in real}
        for section in json.loads(example):
            ours = by_name.get(section.get("name"))
            if ours is None:
                problems.append("formats.md styles --json: no section %r" % section.get("name"))
                continue
            if set(section) != set(ours):
                problems.append("formats.md styles --json: section %s has keys %s, the program's %s"
                                % (section["name"], sorted(section), sorted(ours)))
            params = {p["name"]: p for p in ours.get("parameters", [])}
            for key, value in section.items():
                if key == "parameters":
                    for p in value:
                        if params.get(p.get("name")) != p:
                            problems.append("formats.md styles --json: %s is %s, the program prints %s"
                                            % (p.get("name"), json.dumps(p), json.dumps(params.get(p.get("name")))))
                elif ours.get(key) != value:
                    problems.append("formats.md styles --json: %s.%s differs" % (section["name"], key))
        kinds = [s["name"] for s in real if s["kind"] == "shared"]
        listing = section_of(formats, "## Styles listing")
        for name in kinds:
            if "`%s`" % name not in listing:
                problems.append("formats.md styles --json: the shared section `%s` is not named" % name)
    # The devices listing: the keys the program writes.
    example = fenced_after(formats, "## Devices", "json")
    real = json.loads(subprocess.run([program.binary, "devices", "--json"], capture_output=True, text=True,
                                     env=env, timeout=60).stdout)
    if example is None or sorted(json.loads(example)) != sorted(real):
        problems.append("formats.md devices --json: keys %s, the program's %s"
                        % (sorted(json.loads(example)) if example else None, sorted(real)))
    # The stats example: the keys the program writes for the command it names (a shorter run of it).
    stats_at = formats.find("Example, from `cubism render")
    example = re.compile(r"```json\n(.*?)```", re.S).search(formats, stats_at) if stats_at >= 0 else None
    if example is None:
        problems.append("formats.md: no stats example")
    else:
        stats = os.path.join(folder, "stats-example.json")
        subprocess.run([program.binary, "render", "--input", os.path.join(source_dir, "recordings",
                        "street-640x480.mp4"), "--out", os.path.join(folder, "stats-example/"), "--frames", "2",
                        "--stats", stats], env=env, capture_output=True, timeout=COMMAND_TIMEOUT_S)

        def keys(value, prefix=""):
            names = set()
            for key, inner in (value.items() if isinstance(value, dict) else []):
                names.add(prefix + key)
                names |= keys(inner, prefix + key + ".")
            return names
        ours = keys(json.load(open(stats))) if os.path.exists(stats) else set()
        shown = keys(json.loads(example.group(1)))
        if ours != shown:
            problems.append("formats.md stats example: keys the program does not write %s, keys it lacks %s"
                            % (sorted(shown - ours), sorted(ours - shown)))
    # docs/guide.md, "Outputs": `live` without a display stops at the start with status 1 and that line.
    no_display = dict(env)
    del no_display["DISPLAY"]
    done = subprocess.run([program.binary, "live", "--input", "synth:ball", "--frames", "2", "--osc-port", "0",
                           "--oscquery-port", "0"], cwd=folder, env=no_display, capture_output=True, text=True,
                          timeout=COMMAND_TIMEOUT_S)
    errors = one_error_line(done.stderr)
    if done.returncode != 1 or len(errors) != 1 or not errors[0].startswith("cubism: cannot open a window: X11: "):
        problems.append("guide.md: live without a display: status %d, %s; the guide says status 1 and "
                        "\"cubism: cannot open a window: X11: ...\"" % (done.returncode, errors))
    # The control log's examples: each block of JSON lines is a log `render --controls` reads.
    log_section = section_of(formats, "## Control log")
    for n, block in enumerate(re.findall(r"```\n(.*?)```", log_section, re.S)):
        lines = [l for l in block.split("\n") if l.strip()]
        if not lines or not all(l.startswith("{") for l in lines):
            continue
        path = os.path.join(folder, "control-log-example-%d.jsonl" % n)
        with open(path, "w") as f:
            f.write("\n".join(lines) + "\n")
        done = subprocess.run([program.binary, "render", "--input", "synth:ball?frames=20", "--frames", "2",
                               "--size", SMALL_SIZE, "--controls", path, "--out", path + ".frames/"],
                              cwd=folder, env=env, capture_output=True, text=True, timeout=COMMAND_TIMEOUT_S)
        if done.returncode != 0:
            problems.append("formats.md control log example %d (`%s`...): render --controls: status %d: %s"
                            % (n + 1, lines[0][:40], done.returncode, done.stderr.strip().split("\n")[-1]))
    return problems


# ---------------------------------------------------------------------------


def source_state(source_dir):
    """What the run must not change: the files under recordings/ and docs/ with their sizes and times."""
    state = {}
    for top in ("recordings", "docs", "presets"):
        for root, _, files in os.walk(os.path.join(source_dir, top)):
            for name in files:
                s = os.stat(os.path.join(root, name))
                state[os.path.join(root, name)] = (s.st_size, s.st_mtime_ns)
    return state


def main():
    args = sys.argv[1:]
    checks_only = "--checks-only" in args
    args = [a for a in args if a != "--checks-only"]
    if len(args) != 2:
        sys.exit(__doc__)
    began = time.monotonic()
    binary = os.path.abspath(args[0])
    source_dir = os.path.abspath(args[1])
    makefile = open(os.path.join(source_dir, "Makefile"), encoding="utf-8").read()
    before = source_state(source_dir)
    failures = []

    server = None
    env = dict(os.environ)
    env.update({"CUBISM_LINK_OFFLINE": "1",                   # Ableton Link: a session of one
                "JACK_DEFAULT_SERVER": "cubism-docs-test-none",  # no JACK server: never another test's
                "JACK_NO_START_SERVER": "1"})
    if not env.get("DISPLAY"):
        server, env["DISPLAY"] = start_xvfb()
    work = tempfile.mkdtemp(prefix="cubism-docs-")
    env["XDG_CONFIG_HOME"] = os.path.join(work, "config")  # no user's bindings or presets read, none saved
    fixtures = os.path.join(work, "fixtures")
    os.mkdir(fixtures)
    try:
        # The fixtures are made while the program's options are read and the lines checked.
        with concurrent.futures.ThreadPoolExecutor(1) as side:
            made = None if checks_only else side.submit(make_fixtures, fixtures, source_dir, binary, env)
            program = Program(binary)
            jobs = plan(source_dir, program, makefile, failures)
            if checks_only:
                say("--checks-only: %d lines not run" % len(jobs))
                jobs = []
            if made:
                made.result()
        say("the program's options and the fixtures: %.1f s" % (time.monotonic() - began))
        with concurrent.futures.ThreadPoolExecutor(PARALLEL) as pool:
            examples = pool.submit(check_format_examples, source_dir, program, env, work)
            results = list(pool.map(lambda job: run_one(job, program, fixtures, env), jobs))
            failures += examples.result()
        for command, ran, rc, seconds, problem in results:
            say("%-7s %5.1f s  %s" % ("FAILED" if problem else "ok", seconds, command))
            if problem:
                say("          ran: cubism " + ran)
                failures.append("`%s`: %s" % (command, problem))
    finally:
        shutil.rmtree(work, ignore_errors=True)
        if server:
            server.kill()
            server.wait()
    if source_state(source_dir) != before:
        failures.append("the source tree's recordings/, docs/ or presets/ changed during the run")
    say("%d lines run, %.1f s in all" % (len(jobs), time.monotonic() - began))
    for f in failures:
        say("FAIL " + f)
    sys.exit(1 if failures else 0)


def plan(source_dir, program, makefile, failures):
    """The lines to run, as jobs; what is wrong with any line, added to `failures`."""
    lines = extract(source_dir)
    say("%d command lines in %s" % (len(lines), ", ".join(DOCS)))
    jobs, seen = [], set()
    matched_exclusions = set()
    for doc, number, command in lines:
        for variant in expand(command):
            problem = check_line(variant, program, makefile)
            if problem:
                failures.append("%s:%d: `%s`: %s" % (doc, number, variant, problem))
                continue
            if variant in EXCLUDED:
                matched_exclusions.add(variant)
                say("not run  %s:%d: %s  (%s)" % (doc, number, variant, EXCLUDED[variant]))
                continue
            if variant.split(" ")[0] == "make":
                target = ([w for w in variant.split(" ")[1:] if "=" not in w] or ["all"])[0]
                if target in EXCLUDED_MAKE_TARGETS:
                    say("not run  %s:%d: %s  (%s)" % (doc, number, variant, EXCLUDED_MAKE_TARGETS[target]))
                else:
                    failures.append("%s:%d: `%s`: make %s is not in EXCLUDED_MAKE_TARGETS (a make line is not run)"
                                    % (doc, number, variant, target))
                continue
            if variant in seen:
                continue
            seen.add(variant)
            device = DEVICE_LINES.get(variant, "")
            if device.startswith("/dev/") and os.path.exists(device):
                say("not run  %s:%d: %s  (%s is there: it would be a show on it)" % (doc, number, variant, device))
                continue
            jobs.append((len(jobs), variant, device))
    for stale in sorted(set(EXCLUDED) - matched_exclusions):
        say("note: EXCLUDED names %r, which no doc line is any more" % stale)
    failures += check_inline_options(source_dir, program)
    return jobs


if __name__ == "__main__":
    main()
