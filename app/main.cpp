// The `cubism` command: live, render, install, styles, devices, help. Exit status 0 on success,
// 2 for bad input (one line names what is wrong), 1 for a failure while running.
#include <algorithm>
#include <array>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <system_error>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "app/build_info.hpp"
#include "app/deck.hpp"
#include "app/install_config.hpp"
#include "audio/audio_input.hpp"
#include "capture/source_log.hpp"
#include "app/installation.hpp"
#include "app/pipeline.hpp"
#include "app/session.hpp"
#include "app/stats_json.hpp"
#include "render/output.hpp"
#include "controllers/bindings.hpp"
#include "capture/libcamera_source.hpp"
#include "capture/synthetic_source.hpp"
#include "capture/v4l2_source.hpp"
#include "controllers/hid_input.hpp"
#include "controllers/keyboard.hpp"
#include "controllers/midi_input.hpp"
#include "controllers/presets.hpp"
#include "live/camera_params.hpp"
#include "live/frame_analyser.hpp"
#include "live/echo.hpp"
#include "live/log.hpp"
#include "live/output_file.hpp"
#include "live/mix.hpp"
#include "live/param_set.hpp"
#include "live/style.hpp"
#include "live/transport_params.hpp"
#include "render/gl_context.hpp"

namespace {

using cubism::app::SessionOptions;

// A whole number at least 0 (CLI11 reads "-1" into an unsigned as its wrap-around).
const CLI::Validator kUnsigned(
    [](std::string& text) -> std::string {
      std::uint64_t value = 0;
      const char* end = text.data() + text.size();
      const auto [stop, error] = std::from_chars(text.data(), end, value);
      if (!text.empty() && text.find_first_not_of("0123456789") == std::string::npos && error == std::errc() &&
          stop == end)
        return {};
      return cubism::live::quoted(text) + " is not a whole number from 0 to 18446744073709551615";
    },
    "UINT");

// Prints one line of what went wrong: whatever it echoes cut to a sane length.
int say(int status, const std::string& message) {
  std::fprintf(stderr, "cubism: %s\n", cubism::live::one_line(message).c_str());
  return status;
}

// What the command line says beyond what check_options can tell: a value
// given that means "not given" (--fps 0, --frames -1), --size's text.
struct GivenOptions {
  CLI::Option* fps = nullptr;
  CLI::Option* frames = nullptr;
};

std::string check_given(const GivenOptions& given, const std::string& size, SessionOptions& options) {
  if (given.fps && given.fps->count() > 0 && !(options.fps >= 0.01 && options.fps <= 1000.0))
    return "--fps " + cubism::live::quoted(given.fps->as<std::string>()) + ": must be 0.01..1000 frames a second";
  if (given.frames && given.frames->count() > 0 && !(options.frames >= 1 && options.frames <= cubism::app::kMaxFrames))
    return "--frames " + std::to_string(options.frames) + ": must be 1.." + std::to_string(cubism::app::kMaxFrames);
  if (!size.empty() && !cubism::app::parse_size(size, options.width, options.height))
    return "malformed --size " + cubism::live::quoted(size) + " (expected WxH, 16..8192, e.g. 640x480)";
  return cubism::app::check_options(options);
}

// Why a render of `uri` would have no end of its own, as "is ...: give
// --frames N"; "" when it has one (a file; synth: with frames=N) or when the
// URI is malformed (the render itself says so then).
std::string endless_input(const std::string& uri) {
  const std::string named = cubism::live::quoted(uri);
  if (uri.starts_with("synth:")) {
    std::string error;
    const std::optional<cubism::capture::SyntheticSpec> spec = cubism::capture::parse_synthetic_uri(uri, error);
    if (!spec || spec->frames > 0) return {};
    return named + " is endless (a synth: scene without frames=N): give --frames N";
  }
  if (uri.starts_with("v4l2:") || uri.starts_with("libcamera:")) return named + " is a camera, endless: give --frames N";
  if (const std::size_t scheme = uri.find("://"); scheme != std::string::npos && scheme > 0 &&
                                                  uri.compare(0, scheme, "file") != 0 &&
                                                  uri.find_first_of("/.") > scheme)
    return named + " is a network stream, maybe endless: give --frames N";
  return {};
}

// Options both `live` and `render` take.
GivenOptions add_common(CLI::App& command, SessionOptions& options, std::string& size) {
  GivenOptions given;
  command.add_option("--style", options.style, "style: " + cubism::live::style_names())->capture_default_str();
  command.add_option("--style-b", options.style_b,
                     "layer b's style (its controls: b.STYLE.PARAM); mix.crossfade blends it over layer a");
  command.add_option("--set", options.sets, "NAME=VALUE, a parameter (repeatable; `cubism styles` lists them)");
  command.add_option("--lookahead", options.lookahead, "look-ahead L in frames: the fixed latency")->capture_default_str();
  command.add_option("--past", options.past,
                     "frames kept behind the shown time, at least: grown to what the styles' time ranges reach back, "
                     "within --cube-memory (the line `past: ...` says what was chosen)")
      ->capture_default_str();
  command.add_option("--cube-memory", options.cube_memory_mib,
                     "MiB the cube's frames may take (past + 1 + look-ahead frames, 4 bytes a pixel): bounds the "
                     "past's growth, not --past itself")
      ->capture_default_str();
  command.add_option("--size", size, "output size WxH (default: the input's)");
  command.add_option("--fit", options.fit, "an output of another aspect than the input's: letterbox (black bars), crop or stretch")
      ->capture_default_str();
  command.add_option("--mapping", options.mapping_file,
                     "a mapping TOML (corner pin, mesh warp, soft edges, masks: docs/formats.md) drawn as the last pass");
  command.add_option("--output", options.outputs,
                     "another output, repeatable: view=full|a|b|left|right|region:X:Y:W:H, overlap=F, window, "
                     "monitor=M, mapping=FILE, record=FILE, v4l2=DEVICE (live), out=FILE (render) (docs/formats.md)");
  given.fps = command.add_option("--fps", options.fps,
                                 "output frame rate, 0.01..1000 (default: render, the input's; live, the display's refresh)");
  given.frames = command.add_option("--frames", options.frames, "stop after N output frames (at least 1)");
  command.add_option("--quality", options.quality,
                     "auto: when the analysis falls behind, it gives way in steps, logged (live's default; render "
                     "follows a replayed log's); fixed: never")
      ->check(CLI::IsMember({"auto", "fixed"}));
  command.add_option("--seed", options.seed, "seed of the styles' random choices")->capture_default_str()->check(kUnsigned);
  command.add_option("--stats", options.stats_file, "write timing and frame counts as JSON to FILE");
  command.add_option("--stream-out", options.stream_out,
                     "also send what is shown as low-latency H.264 in MPEG-TS to srt://HOST:PORT?mode=listener|caller, "
                     "udp://HOST:PORT or rtp://HOST:PORT (render: at --fps; an SRT listener waits for its caller)");
  command.add_option("--shader-dir", options.shader_dir, "read shaders from DIR (live: reload them when they change)");
  command.add_option("--show", options.show,
                     "analysis: draw what the styles see over the output (analysis.overlay: flow, flow_arrows, "
                     "importance, orientation)");
  command.add_option("--atlas", options.atlas_file,
                     "a brush image (PNG with alpha; the stroke along x) for impressionist.atlas=file");
  command.add_option("--shards", options.shards_file, "a shard set (JSON: swept lines and ellipses) for the shards style");
  command.add_option("--camera-size", options.camera_size, "a camera's size, WxH (the nearest mode it has)")
      ->capture_default_str();
  command.add_option("--camera-fps", options.camera_fps, "a camera's rate (the nearest it has)")->capture_default_str();
  command.add_flag("--wait-camera", options.wait_camera, "wait for a camera that is not there yet (else: an error)");
  command.add_option("--input2", options.input2,
                     "a second stream (URI, as --input; live: looped) for shards.side_stream=input2");
  command.add_option("--presets", options.presets_folder,
                     "presets folder, the only one read (default: " +
                         cubism::controllers::default_presets_folder().string() + ", then the shipped presets in " +
                         cubism::controllers::shipped_presets_folder().string() + ")");
  command.add_option("--preset", options.preset, "recall this preset of the style before the first frame");
  command.add_option("--lfo", options.lfos,
                     "NAME=SHAPE[:DEPTH[:DIVISION]]: a beat-synced LFO on a parameter (sine|triangle|square|saw, "
                     "depth 0..1 of the range, beats per cycle; repeatable)");
  return given;
}

// What this machine offers: cameras (V4L2 with their modes, libcamera),
// monitors, MIDI ports (ALSA sequencer, JACK), HID devices and audio inputs, named as
// --input, --monitor and bindings name them; plainly "none" where there are none.
int print_devices(bool as_json) {
  using cubism::controllers::MidiApi;
  nlohmann::json json = nlohmann::json::object();
  auto system = cubism::capture::make_system_v4l2();
  nlohmann::json v4l2 = nlohmann::json::array();
  std::string text = "Cameras (V4L2, as --input):";
  const auto cameras = cubism::capture::list_v4l2_cameras(*system);
  if (cameras.empty()) text += " none\n";
  else text += "\n";
  for (const auto& camera : cameras) {
    nlohmann::json modes = nlohmann::json::array();
    std::string list;
    for (const auto& m : camera.modes) {
      modes.push_back({{"format", cubism::capture::fourcc_name(m.fourcc)}, {"width", m.width}, {"height", m.height}, {"fps", m.fps}});
      list += "    " + cubism::capture::fourcc_name(m.fourcc) + " " + std::to_string(m.width) + "x" + std::to_string(m.height) +
              " @ " + std::to_string(static_cast<int>(m.fps + 0.5)) + "\n";
    }
    v4l2.push_back({{"uri", camera.uri}, {"card", camera.card}, {"bus", camera.bus}, {"modes", modes}});
    text += "  " + camera.uri + "  " + camera.card + " (" + camera.bus + ")\n" + list;
  }
  json["v4l2"] = v4l2;
  std::string error;
  const auto libcameras = cubism::capture::list_libcamera_cameras(error);
  text += "Cameras (libcamera, as --input libcamera:N):";
  text += !error.empty() ? " unavailable: " + error + "\n" : libcameras.empty() ? " none\n" : "\n";
  for (const std::string& line : libcameras) text += "  " + line + "\n";
  json["libcamera"] = libcameras;
  std::string monitor_error;
  const auto monitors = cubism::render::list_monitors(monitor_error);
  text += "Monitors:";
  text += !monitor_error.empty() ? " " + monitor_error + "\n" : monitors.empty() ? " none\n" : "\n";
  for (const std::string& line : monitors) text += "  " + line + "\n";
  json["monitors"] = monitors;
  for (const auto& [api, name] : {std::pair{MidiApi::alsa, "ALSA sequencer"}, std::pair{MidiApi::jack, "JACK"}}) {
    std::vector<std::string> ports;
    const std::string midi_error = cubism::controllers::list_midi_ports(api, ports);
    text += std::string("MIDI (") + name + "):";
    text += !midi_error.empty() ? " unavailable: " + midi_error + "\n" : ports.empty() ? " no ports\n" : "\n";
    for (const std::string& port : ports) text += "  " + port + "\n";
    json[api == MidiApi::alsa ? "midi_alsa" : "midi_jack"] = ports;
  }
  cubism::controllers::HidapiBackend hid;
  text += "HID (vendor:product[:serial], as `hid = ...` in bindings):\n";
  const std::string listing = cubism::controllers::describe_hid_devices(hid);
  nlohmann::json hid_lines = nlohmann::json::array();
  for (std::size_t start = 0; start < listing.size();) {
    const std::size_t end = listing.find('\n', start);
    const std::string line = listing.substr(start, end - start);
    if (!line.empty()) {
      text += "  " + line + "\n";
      if (line.rfind("no HID", 0) != 0) hid_lines.push_back(line);
    }
    if (end == std::string::npos) break;
    start = end + 1;
  }
  json["hid"] = hid_lines;
  std::vector<cubism::audio::AudioDevice> audio_devices;
  const std::string audio_error = cubism::audio::list_audio_devices(audio_devices);
  text += "Audio inputs (RtAudio: index, API, name; `jack`: a JACK input port of our own):";
  text += audio_devices.empty() ? (audio_error.empty() ? " none\n" : " unavailable: " + audio_error + "\n") : "\n";
  nlohmann::json audio = nlohmann::json::array();
  for (const auto& d : audio_devices) {
    audio.push_back({{"index", d.index}, {"api", d.api}, {"name", d.name}, {"channels", d.channels},
                     {"rate", d.preferred_rate}, {"default", d.is_default}});
    text += "  " + std::to_string(d.index) + "  " + d.api + "  " + d.name + " (" + std::to_string(d.channels) + " ch, " +
            std::to_string(d.preferred_rate) + " Hz" + (d.is_default ? ", default" : "") + ")\n";
  }
  json["audio"] = audio;
  if (as_json) std::cout << json.dump(2) << '\n';
  else std::fputs(text.c_str(), stdout);
  return 0;
}

// `cubism styles [NAME] [--json]`: every style and the sections they share
// (analysis, camera, mix, transport) with their parameters, or the one NAME
// names (as JSON: that section's object alone). Text: one line a section, then a
// row a parameter, in columns as wide as the section's widest entry.
int print_styles(const std::string& only, bool as_json) {
  cubism::live::ParamSet params;
  std::vector<std::unique_ptr<cubism::live::Style>> styles;
  struct Section {
    std::string name, description;
    const char* kind;
    std::size_t first, last;  // its parameters' ids
  };
  std::vector<Section> sections;
  auto declared = [&](std::string_view name, std::string_view description, const char* kind, std::size_t first) {
    sections.push_back({std::string(name), std::string(description), kind, first, params.size()});
  };
  for (const cubism::live::StyleEntry& entry : cubism::live::style_catalog()) {
    const std::size_t first = params.size();
    styles.push_back(entry.make(1));
    styles.back()->declare(params);
    declared(entry.name, entry.description, "style", first);
  }
  std::size_t first = params.size();
  cubism::live::declare_analysis_params(params);
  declared("analysis", "the analysis of the cube that the styles read (flow, gradient, importance, low-pass)",
           "shared", first);
  first = params.size();
  cubism::live::declare_camera_params(params);
  declared("camera", "a camera's picture controls (V4L2 cameras that have them; manual values apply with the "
           "automatic mode off)", "shared", first);
  first = params.size();
  cubism::live::declare_mix_params(params);
  declared("mix", "the two layers' crossfader, blend, style-switch time and master fader (mix.*), and the post "
           "controls on the final picture (post.*); layer b's own controls are its style's, prefixed b.",
           "shared", first);
  first = params.size();
  cubism::live::declare_transport_params(params);
  declared("transport", "a clip's transport under --transport: play, speed (reverse below 0), loop points and "
           "scrub; restart, cue points and jumps are actions", "shared", first);

  if (!only.empty()) {
    const auto found = std::find_if(sections.begin(), sections.end(), [&](const Section& s) { return s.name == only; });
    if (found == sections.end()) {
      std::string shared;
      for (const Section& s : sections)
        if (std::string_view(s.kind) == "shared") shared += (shared.empty() ? "" : ", ") + s.name;
      return say(2, "unknown style " + cubism::live::quoted(only) + " (styles: " + cubism::live::style_names() +
                        "; shared sections: " + shared + ")");
    }
    sections = {*found};
  }

  static const char* kTypes[] = {"real", "integer", "boolean", "choice"};
  nlohmann::json json = nlohmann::json::array();
  using Row = std::array<std::string, 6>;  // name, type, range, default, read, description
  std::vector<std::pair<const Section*, std::vector<Row>>> text;
  for (const Section& section : sections) {
    nlohmann::json style = {{"name", section.name}, {"kind", section.kind}, {"description", section.description},
                            {"parameters", nlohmann::json::array()}};
    std::vector<Row> rows;
    for (std::size_t i = section.first; i < section.last; ++i) {
      const auto id = static_cast<cubism::live::ParamId>(i);
      const cubism::live::ParamSpec& spec = params.spec(id);
      const char* type = kTypes[static_cast<int>(spec.type)];
      const char* read_at = spec.read_at == cubism::live::ReadAt::slice ? "slice" : "ingest";
      nlohmann::json p = {{"name", spec.name}, {"type", type}, {"min", spec.min}, {"max", spec.max},
                          {"default", spec.default_value}, {"read", read_at}, {"unit", spec.unit},
                          {"description", spec.description}};
      std::string range = params.format(id, spec.min) + " .. " + params.format(id, spec.max);
      if (!spec.choices.empty()) {
        // The numbers are indices into "choices"; by name too, as --set takes them.
        p["choices"] = spec.choices;
        p["default_choice"] = params.format(id, spec.default_value);
        p["min_choice"] = params.format(id, spec.min);
        p["max_choice"] = params.format(id, spec.max);
        range.clear();
        for (const std::string& c : spec.choices) range += (range.empty() ? "" : "|") + c;
      }
      style["parameters"].push_back(p);
      rows.push_back({spec.name, type, range, "default " + params.format(id, spec.default_value), read_at,
                      spec.description});
    }
    // One style asked for: the object itself.
    if (!only.empty()) json = style;
    else json.push_back(style);
    text.emplace_back(&section, std::move(rows));
  }
  if (as_json) {
    std::cout << json.dump(2) << '\n';
    return 0;
  }
  std::string out;
  for (const auto& [section, rows] : text) {
    std::array<std::size_t, 5> width{};  // each section's own; the description runs on
    for (const Row& row : rows)
      for (std::size_t c = 0; c < width.size(); ++c) width[c] = std::max(width[c], row[c].size());
    out += section->name + ": " + section->description + "\n";
    for (const Row& row : rows) {
      out += "  ";
      for (std::size_t c = 0; c < width.size(); ++c) out += row[c] + std::string(width[c] - row[c].size() + 2, ' ');
      out += row[5] + "\n";
    }
  }
  std::fputs(out.c_str(), stdout);
  return 0;
}

int report(const cubism::app::SessionResult& result) {
  if (!result.error.empty()) say(result.exit_code, result.error);
  return result.exit_code;
}

// `cubism live` (and `cubism` with no command): its options, then the run.
struct LiveCommand {
  SessionOptions options;
  std::string size;
  bool no_midi = false, no_hid = false, no_panel = false;
  std::vector<std::string> inputs;  // --input, repeatable
  GivenOptions given;
  CLI::App* command = nullptr;

  void add_to(CLI::App& app) {
    command = app.add_subcommand("live", "play live in a window");
    command->add_option("--input", inputs,
                     "input URI: a file, synth:ball|pan|index|halves, v4l2:/dev/videoN|BY-ID-NAME|CARD, libcamera:N|ID "
                     "(default: the first camera, else a bundled recording, looped); given again, an input bank: "
                     "inputs 0, 1, ... in order, switched by /cubism/input N and the bindings' input action");
    // The input bank (docs/formats.md, "Decks").
    command->add_option("--deck", options.deck_file,
                     "a deck (TOML): the show's inputs as [[scene]] tables with their styles, presets and sets, "
                     "switched live (docs/formats.md); instead of --input");
    command->add_option("--quantize", options.quantize,
                     "input switches, style switches and preset recalls wait for the next beat or bar of the tempo: "
                     "off, beat or bar (the control mix.quantize)")
        ->check(CLI::IsMember({"off", "beat", "bar"}))
        ->capture_default_str();
    given = add_common(*command, options, size);
    command->add_flag("--fullscreen", options.fullscreen, "fill the primary monitor (or --monitor's); the cursor hidden");
    command->add_option("--monitor", options.monitor,
                     "fullscreen on this monitor: an index or part of its name (`cubism devices`); if it is unplugged the "
                     "show goes on in a window and returns when it is back");
    command->add_option("--control-monitor", options.control_monitor,
                     "the performer's screen (the panel, previews, tempo, meters, log) fullscreen on this monitor "
                     "(index or part of a name), the output showing the picture only; `window`: in a window beside "
                     "the output. With one monitor the panel stays over the picture");
    command->add_flag("--loop", options.loop, "loop a file input instead of ending with it");
    command->add_flag("--transport", options.transport,
                      "play a file input through the clip transport (transport.*: speed, reverse, loop points, cues, "
                      "scrub); the clip is decoded whole into memory");
    options.osc_port = 9000;
    options.midi = true;
    command->add_option("--bindings", options.bindings_file,
                     "TOML bindings of MIDI and HID controls and of the sound in (default: " +
                         cubism::controllers::default_bindings_path().string() + " if it exists); reloaded when it changes");
    command->add_option("--osc-port", options.osc_port, "OSC UDP port (0: a free one, logged; -1: no OSC)")
        ->capture_default_str();
    command->add_option("--osc-bind", options.osc_bind, "address OSC listens on")->capture_default_str();
    options.oscquery_port = 9001;
    command->add_option("--osc-feedback", options.osc_feedback,
                     "also send every parameter change to HOST:PORT as OSC, /cubism/[b/]STYLE/PARAM f in 0..1 "
                     "(repeatable; clients can also send /cubism/subscribe)");
    command->add_option("--osc-forward", options.osc_forward,
                     "forward every control change applied here (any source: MIDI, HID, OSC, keys, panel, presets) "
                     "to another instance's OSC port HOST:PORT, so several machines play one show (repeatable; "
                     "what came from a forward is not forwarded again; with --link, tempo and phase are Link's)");
    command->add_option("--oscquery-port", options.oscquery_port,
                     "OSCQuery (the OSC addresses, their ranges and values as JSON over HTTP) on 127.0.0.1 at this "
                     "port (0: a free one, logged; -1: none; none without OSC)")
        ->capture_default_str();
    command->add_flag("--no-midi", no_midi, "no MIDI port");
    command->add_option("--midi-api", options.midi_api, "MIDI through auto (the ALSA sequencer, else JACK), alsa or jack")
        ->capture_default_str();
    command->add_option("--midi-port", options.midi_port,
                     "name of the virtual MIDI input port (the feedback output, for `feedback = true` bindings, is NAME-out)")
        ->capture_default_str();
    command->add_option("--midi-connect", options.midi_connect,
                     "MIDI ports to connect: all, none, or comma-separated name fragments")
        ->capture_default_str();
    command->add_flag("--link", options.link,
                      "join an Ableton Link session: the tempo clock (LFOs, --quantize) takes its tempo and phase "
                      "(a bar of 4 beats), and a tap or a MIDI clock changes the session's tempo");
    // Sound in (docs/guide.md, "Music").
    command->add_option("--audio-in", options.audio_in,
                     "an audio input: jack (a JACK input port of our own, cubism-audio:audio_in, for other clients to "
                     "connect to), an index or part of a name from `cubism devices`, or alsa:|pulse:|jack: and one; "
                     "waited for and reconnected. Its levels, bands, onsets, beats and tempo drive the audio bindings "
                     "and the panel's meters");
    command->add_option("--audio-jack-server", options.audio_jack_server,
                     "the JACK server --audio-in joins (default: $JACK_DEFAULT_SERVER, else JACK's default)");
    command->add_option("--record-audio", options.record_audio,
                     "write what --audio-in reads (mono, as analysed) to FILE.wav (replay with render --audio FILE.wav)");
    command->add_option("--tempo", options.tempo,
                     "what leads the tempo clock (LFOs, --quantize): default (taps, MIDI clock) or audio (the tempo and "
                     "beats --audio-in hears, once its confidence is 0.5 or more; not with --link)")
        ->check(CLI::IsMember({"default", "audio"}))
        ->capture_default_str();
    command->add_option("--record-input", options.record_input,
                     "write the frames that enter the cube to FILE.mkv, losslessly (FFV1), with their indices and "
                     "capture times in the file (replay with render --input FILE.mkv)");
    command->add_option("--outage-still", options.outage_still,
                     "an image to fade to while no input frame comes (a camera lost; back when frames return), "
                     "instead of holding the last picture");
    command->add_option("--heartbeat", options.heartbeat,
                     "rewrite FILE every second with the frames presented, for a supervisor (under systemd, "
                     "Type=notify units also get READY=1 and WATCHDOG=1; docs/cubism.service)");
    command->add_option("--v4l2-out", options.v4l2_out,
                     "also write what is shown to a v4l2loopback device, /dev/videoN (YUYV or RGB24), for OBS or a video call");
    command->add_option("--record-output", options.record_output,
                     "write what is shown to FILE.mkv or FILE.mp4 (H.264, on its own thread; a crash leaves a playable file)");
    command->add_option("--record-controls", options.record_controls,
                     "write every control event to FILE.jsonl (replay with render --controls)");
    command->add_flag("--no-hid", no_hid, "do not open the HID devices the bindings name");
    command->add_flag("--no-panel", no_panel, "start with the control panel hidden (Tab shows it)");
    command->add_option("--cycle-styles", options.cycle_styles,
                        "switch to the next style SECONDS after each began to show (counted in output frames; N goes "
                        "on at once), its name over the picture and in the log (-v): every style in turn, as `make demo` "
                        "shows them (0: off)")
        ->check(CLI::Range(0.0, 3600.0));
    command->footer("Keys: " + cubism::controllers::describe_key_bindings() + ".");
  }

  int run() {
    options.midi = !no_midi;
    options.panel = !no_panel;
    options.hid = !no_hid;
    if (std::string error = check_given(given, size, options); !error.empty()) return say(2, error);
    if (options.bindings_file.empty() && std::filesystem::exists(cubism::controllers::default_bindings_path()))
      options.bindings_file = cubism::controllers::default_bindings_path().string();
    if (!inputs.empty() && !options.deck_file.empty()) return say(2, "--input and --deck: give one or the other");
    if (!inputs.empty()) {
      options.input = inputs.front();
      options.more_inputs.assign(inputs.begin() + 1, inputs.end());
    }
    if (options.input.empty() && options.deck_file.empty()) {  // the first camera, else the bundled recording (looped)
      options.input = cubism::app::first_camera();
      if (options.input.empty()) {
        options.input = cubism::app::default_input();
        options.loop = true;
        cubism::live::log_warning("no camera found: playing " + options.input + " (looped)");
      } else {
        cubism::live::log_info("camera: " + options.input);
      }
    }
    return report(cubism::app::run_live(options));
  }
};

// `cubism render`.
struct RenderCommand {
  SessionOptions options;
  std::string size;
  std::vector<std::string> inputs;  // --input, repeatable
  GivenOptions given;
  CLI::App* command = nullptr;

  void add_to(CLI::App& app) {
    command = app.add_subcommand("render", "render headless to an MP4 or a PNG folder, as fast as possible");
    command->add_option("--input", inputs,
                       "input URI: a file, synth:ball|pan|index|halves, v4l2:..., libcamera:...; given again, an "
                       "input bank: inputs 0, 1, ... in order, switched where the --controls log says");
    command->add_option("--deck", options.deck_file,
                       "a deck (TOML, as live --deck): the inputs, switched where the --controls log says; "
                       "instead of --input");
    given = add_common(*command, options, size);
    command->add_option("--out", options.out,
                       "OUT.mp4 (H.264), OUT.mov (ProRes 4444), OUT.mkv (FFV1) or FOLDER/ (frame_00000.png ...)")
        ->required();
    command->add_flag("--alpha", options.alpha,
                      "transparent where the style draws nothing (gaps, with its video background off): in a "
                      "FOLDER/ of RGBA PNGs, a .mov or a .mkv (straight alpha); an .mp4 or --stream-out stays opaque");
    command->add_option("--controls", options.controls_file,
                       "replay a control log (JSONL, from live --record-controls or written by hand)");
    command->add_option("--bindings", options.bindings_file,
                       "TOML bindings, as live reads them: for the device events of a control log, and the audio "
                       "bindings (audio = \"low\" ...) that follow --audio");
    command->add_option("--audio", options.audio_file,
                       "a sound (WAV, FLAC, or a video's audio track: the input file itself) analysed at the render "
                       "clock, as live analyses its --audio-in, for the audio bindings; at most an hour; silence "
                       "after its end. With --controls, the log's audio-driven changes win over the bindings'");
    command->add_option("--stream-wait", options.stream_wait,
                       "with --stream-out: give up (status 1) when no peer (an SRT listener's caller, a caller's "
                       "listener) came within SECONDS; 0: wait without end")
        ->capture_default_str()
        ->check(CLI::Range(0.0, 1e6));
  }

  int run(bool quiet) {
    // An empty --out would render to nowhere (what benchmarks ask for through SessionOptions).
    if (options.out.empty()) return say(2, "--out \"\": expected a file ending in .mp4 or a folder ending in /");
    if (std::string error = check_given(given, size, options); !error.empty()) return say(2, error);
    if (!inputs.empty() && !options.deck_file.empty()) return say(2, "--input and --deck: give one or the other");
    if (inputs.empty() && options.deck_file.empty()) {  // the bundled clip, never a camera
      options.input = cubism::app::default_input();
      cubism::live::log_info("no --input: playing " + options.input);
    }
    if (!inputs.empty()) {
      options.input = inputs.front();
      options.more_inputs.assign(inputs.begin() + 1, inputs.end());
    }
    // An input without an end would render until the disk is full: refused,
    // unless --frames says how long, or a --controls log (a live run's frame lines).
    if (given.frames->count() == 0 && options.controls_file.empty()) {
      std::string first = inputs.empty() ? std::string() : inputs.front();
      if (first.empty() && !options.deck_file.empty()) {
        cubism::app::Deck deck;
        if (cubism::app::load_deck(options.deck_file, options.presets_folder, deck).empty() && !deck.scenes.empty())
          first = deck.scenes.front().config.input;
      }
      if (std::string endless = endless_input(first); !endless.empty())
        return say(2, (inputs.empty() ? "the deck's input 0 " : "--input ") + endless);
    }
    // --alpha where a sink cannot carry it: said once, and the render goes on opaque there.
    if (options.alpha && !cubism::render::file_output_takes_alpha(options.out))
      cubism::live::log_warning("--alpha: " + options.out + " is H.264, which has no alpha: written opaque (a .mov, "
                                ".mkv or FOLDER/ carries it)");
    if (options.alpha && !options.stream_out.empty())
      cubism::live::log_warning("--alpha: --stream-out sends H.264, which has no alpha: sent opaque");
    if (options.alpha && !options.mapping_file.empty())
      cubism::live::log_warning("--alpha: the --mapping pass draws an opaque picture: the output has no transparency");
    options.progress = !quiet;
    return report(cubism::app::run_render(options));
  }
};

// `cubism install`.
struct InstallCommand {
  std::string config;
  bool check = false, windowed = false, unpaced = false;
  std::int64_t frames = -1;
  std::string shader_dir;
  std::string stats_file;
  CLI::Option* frames_option = nullptr;
  CLI::App* command = nullptr;

  void add_to(CLI::App& app) {
    command = app.add_subcommand(
        "install", "run an installation: a playlist of scenes, looped or on a schedule, fullscreen, unattended");
    command->add_option("--config", config, "the installation (TOML; docs/formats.md, docs/installation.toml)")
        ->required();
    command->add_flag("--check", check, "read and check the config, then stop (status 2 names what is wrong)");
    command->add_flag("--windowed", windowed, "in a window of output.size, whatever the config says");
    frames_option = command->add_option("--frames", frames, "stop after N output frames (at least 1)");
    command->add_flag("--unpaced", unpaced,
                      "as fast as the machine goes, each scene stepped frame for frame with its input (files and synthetic scenes: rehearsals, tests)");
    command->add_option("--shader-dir", shader_dir, "read shaders from DIR");
    command->add_option("--stats", stats_file,
                        "write frames presented, scene turns, restarts and missed deadlines as JSON to FILE at the end");
    command->footer("Keys: Q or Escape quits, F11 toggles fullscreen. Under systemd: docs/cubism.service.");
  }

  // The options' checks, before the config is read.
  std::string check_arguments() const {
    if (frames_option->count() > 0 && !(frames >= 1 && frames <= cubism::app::kMaxFrames))
      return "--frames " + std::to_string(frames) + ": must be 1.." + std::to_string(cubism::app::kMaxFrames);
    std::error_code ec;
    if (!shader_dir.empty() && !std::filesystem::is_directory(shader_dir, ec))
      return "--shader-dir " + cubism::live::quoted(shader_dir) + ": no such folder";
    cubism::live::OutputFile target;
    if (!stats_file.empty())
      if (std::string error = cubism::live::resolve_output_file(stats_file, true, target); !error.empty())
        return "--stats " + error;
    return {};
  }

  int run() {
      if (std::string error = check_arguments(); !error.empty()) return say(2, error);
      cubism::app::InstallOptions install_options;
      if (std::string error = cubism::app::load_install_config(config, install_options.config); !error.empty())
        return say(2, error);
      if (check) {
        std::printf("%s: %zu scenes, good\n", config.c_str(), install_options.config.scenes.size());
        return 0;
      }
      if (windowed) install_options.config.fullscreen = false;
      install_options.paced = !unpaced;
      install_options.frames = frames;
      install_options.shader_dir = shader_dir;
      const cubism::app::InstallResult result = cubism::app::run_installation(install_options);
      if (!result.error.empty()) say(result.exit_code, result.error);
      if (!stats_file.empty() && result.exit_code == 0)
        if (std::string error = cubism::app::write_install_stats(result, stats_file); !error.empty()) return say(1, error);
      return result.exit_code;
    
  }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Cubism: a live video instrument. Frames enter a sliding space-time video cube; styles grow "
               "stroke-solids inside it; every output frame is a slice of them, drawn with OpenGL.\n"
               "With no command, plays `live` on the default input.",
               "cubism"};
  app.set_version_flag("-V,--version", cubism::app::version_text());
  int verbose = 0;
  bool quiet = false;
  app.add_flag("-v,--verbose", verbose, "say more (-vv: debug)");
  app.add_flag("-q,--quiet", quiet, "errors only");
  app.require_subcommand(0, 1);
  app.fallthrough();  // -v and -q also after the command

  LiveCommand live;
  live.add_to(app);
  RenderCommand render;
  render.add_to(app);
  InstallCommand install;
  install.add_to(app);
  bool styles_json = false;
  std::string styles_only;
  CLI::App* styles = app.add_subcommand("styles", "list every style and its parameters, or STYLE's alone");
  styles->add_option("STYLE", styles_only, "one style (or shared section: analysis, camera, mix, transport)");
  styles->add_flag("--json", styles_json, "as JSON (an array of sections; with STYLE, its object)");

  bool devices_json = false;
  CLI::App* devices = app.add_subcommand("devices", "list the cameras, monitors, MIDI ports, HID devices and audio inputs there are");
  devices->add_flag("--json", devices_json, "as JSON");

  std::string help_topic;
  CLI::App* help = app.add_subcommand("help", "print this help, or COMMAND's (as `cubism COMMAND --help`)");
  help->add_option("COMMAND", help_topic, "a command");

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // The command whose options were being read when it went wrong.
    const std::vector<CLI::App*> parsed = app.get_subcommands();
    const std::string where = parsed.empty() ? "cubism" : "cubism " + parsed.back()->get_name();
    return say(2, cubism::live::one_line(e.what()) + " (see `" + where + " --help`)");
  }
  if (*help) {
    if (help_topic.empty()) {
      // The top help as `cubism --help` prints it (app.help() would print the selected `help`'s).
      std::cout << app.get_formatter()->make_help(&app, app.get_name(), CLI::AppFormatMode::Normal);
      return 0;
    }
    for (const CLI::App* command : app.get_subcommands({}))
      if (command->get_name() == help_topic) {
        std::cout << command->help(app.get_name());
        return 0;
      }
    std::string names;
    for (const CLI::App* command : app.get_subcommands({})) names += (names.empty() ? "" : ", ") + command->get_name();
    return say(2, "help: unknown command " + cubism::live::quoted(help_topic) + " (commands: " + names + ")");
  }
  using cubism::live::LogLevel;
  cubism::live::set_log_level(quiet ? LogLevel::error
                                    : verbose >= 2 ? LogLevel::debug
                                    : verbose == 1 ? LogLevel::info
                                                   : LogLevel::warning);
  // The libraries' own log: their errors and warnings at -v, the rest at -vv
  // (FFmpeg's, and libx264's through it, below; OpenCV's straight to stderr).
  using cubism::capture::LibraryLogLevel;
  cubism::capture::set_library_log_level(quiet || verbose == 0 ? LibraryLogLevel::errors
                                         : verbose == 1        ? LibraryLogLevel::warnings
                                                               : LibraryLogLevel::info);
  // Capture's warnings and FFmpeg's own log into ours (FFmpeg's at -v).
  cubism::capture::set_source_log([](cubism::capture::SourceLogLevel level, std::string_view line) {
    using cubism::capture::SourceLogLevel;
    cubism::live::log(level == SourceLogLevel::warning ? LogLevel::warning
                      : level == SourceLogLevel::info  ? LogLevel::info
                                                       : LogLevel::debug,
                      line);
  });

  if (*styles) return print_styles(styles_only, styles_json);
  // What a library throws before a show's frames begin (a GL object that
  // cannot be made at start) is a failure with its message, not an abort.
  try {
    if (*install.command) return install.run();
    if (*devices) return print_devices(devices_json);
    if (*render.command) return render.run(quiet);
    return live.run();  // `live`, or no command at all
  } catch (const std::exception& e) {
    return say(1, e.what());
  }
}
