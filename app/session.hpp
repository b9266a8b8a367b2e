// A run of the instrument: input -> engine -> style -> renderer -> output,
// either live (threads, the live clock, a window) or rendered (stepped
// synchronously, the render clock, a file). The command line and the tests
// both drive it through here.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "live/stage_times.hpp"

namespace cubism::render {
class RenderTarget;
}

namespace cubism::capture {
class V4l2Device;
}

namespace cubism::app {

struct SessionOptions {
  std::string input;                 // URI (docs/architecture.md, "Names")
  std::string camera_size = "1280x720";  // what a camera is asked for (the nearest mode it has)
  double camera_fps = 30.0;
  bool wait_camera = false;          // a camera not there at start is waited for, not an error
  std::string input2;                // a second stream for the styles that show one (shards); empty: none
  std::string style = "mosaic";
  std::string style_b;               // layer b's style (docs/architecture.md, "Names": its controls are b.*); empty: no layer b
  std::vector<std::string> sets;     // "NAME=VALUE", applied in order
  int lookahead = 10;
  int past = 60;
  int width = 0, height = 0;         // output size; 0: the input's
  std::string fit = "letterbox";     // an output of another aspect than the input's: letterbox, crop or stretch (--fit)
  std::string mapping_file;          // the output mapping (render/mapping.hpp, --mapping): the last pass; empty: none
  // More outputs (`--output SPEC`, app/view_outputs.hpp): each a view of the
  // show (full, a, b, a region) through a mapping of its own, to a window or a sink.
  std::vector<std::string> outputs;
  double fps = 0.0;                  // output rate; 0: the input's
  std::int64_t frames = -1;          // output frames; -1: until the input ends (live: until closed)
  std::uint64_t seed = 1;
  std::string stats_file;            // JSON written at the end, if set
  std::string shader_dir;            // shaders read (and, live, watched) from here
  std::string show;                  // "analysis": what the styles see, over the output (analysis.overlay picks)
  std::string atlas_file;            // a brush image for impressionist.atlas=file
  std::string shards_file;           // a shard set (JSON) for the shards style
  std::string bindings_file;         // TOML bindings (live: watched and reloaded)
  std::string presets_folder;        // presets (TOML); empty: under the XDG config directory
  std::string preset;                // recalled before the first frame
  std::vector<std::string> lfos;     // "NAME=SHAPE[:DEPTH[:DIVISION]]"
  // The cube's room (docs/architecture.md, "Time": the past grows to what the styles' ranges need)
  int cube_memory_mib = 512;         // the most the cube's frames take (4 bytes a pixel); bounds the past's growth
  bool grow_past = true;             // false: the cube holds `past` exactly (an installation's configured past)
  // render only
  std::string controls_file;         // a control log to replay (JSONL)
  // A sound (WAV, FLAC, a video's audio track) analysed at the render clock
  // for the audio bindings (docs/guide.md, "An offline music video"); empty: none.
  std::string audio_file;
  std::string quality;               // "auto" or "fixed"; "": live auto, render fixed unless the log holds decisions
  std::string out;                   // "*.mp4", "*.mov", "*.mkv" or "folder/"; empty: render to nowhere (benchmarks)
  bool alpha = false;                // --alpha: transparent where a style draws nothing, in a PNG folder, .mov or .mkv
  bool progress = false;             // progress bar on stderr
  // live only
  bool window = true;                // false: headless, paced by the output rate (tests)
  bool fullscreen = false;
  std::string monitor;               // fullscreen on this monitor (index or part of its name)
  bool loop = false;
  bool transport = false;            // the input played through the clip transport (capture/clip_transport.hpp)
  int osc_port = -1;                 // -1: no OSC; 0: a free port (logged)
  std::string osc_bind = "127.0.0.1";
  bool midi = false;                 // a virtual MIDI port through JACK
  std::string midi_api = "auto";     // auto (ALSA sequencer, else JACK), alsa, jack
  std::string midi_port = "cubism";
  std::string midi_connect = "all";  // hardware ports: all, none, or name fragments
  std::string record_controls;       // write every control event here (JSONL)
  std::string record_input;          // write the frames that entered the cube here (FFV1 in Matroska)
  std::string outage_still;          // an image faded to while no input frame comes (a camera lost), and back
  std::string heartbeat;             // rewritten every second with the frames presented (and systemd's watchdog pinged)
  std::string v4l2_out;              // a v4l2loopback node to write what is shown to (OBS, video calls)
  // The device layer v4l2_out goes through; empty: the system's (a bench or a test gives a fake one).
  std::function<std::unique_ptr<capture::V4l2Device>()> v4l2_device;
  std::string record_output;         // write what is shown here (H.264 in MKV or fragmented MP4, crash-safe)
  std::string stream_out;            // send what is shown here: srt://, udp://, rtp:// (render/stream_out.hpp)
  double stream_wait = 0.0;          // render --stream-wait: seconds its peer is waited for at the start; 0: without end
  bool hid = false;                  // open the HID devices the bindings name
  bool link = false;                 // Ableton Link: the tempo clock follows the session (controllers/link_tempo.hpp)
  bool link_discovery = true;        // false: a session of one, off the network (tests; also CUBISM_LINK_OFFLINE=1)
  bool panel = true;                 // the control panel in the window (Tab hides it)
  double cycle_styles = 0.0;         // live: the next style (as key N) this many seconds, in output frames, after each began to show; its name over the picture (the demo); 0: off
  // Sound in (`--audio-in`, app/live_audio.hpp): an audio input's device as
  // audio::AudioInputOptions::device names it ("jack": our own port
  // cubism-audio:audio_in; an index; part of a name; "alsa:", "pulse:", "jack:"
  // first); empty: none. Waited for and reconnected; its blocks go to
  // Controls::hear each frame.
  std::string audio_in;
  std::string audio_jack_server;     // the JACK server it joins ("": JACK_DEFAULT_SERVER, else JACK's default)
  std::string record_audio;          // --record-audio: what the audio input reads, to this WAV file (needs audio_in)
  std::string tempo = "default";     // what leads the tempo clock: "default" (taps, MIDI clock; --link) or "audio" (needs audio_in)
  // The input bank (docs/formats.md, "Decks"): more inputs than `input`,
  // switched during the show; every input's scene is opened at the start.
  std::vector<std::string> more_inputs;  // inputs 1, 2, ... (`input` is input 0)
  std::string deck_file;             // a deck (TOML [[scene]] tables): the inputs, with their styles and presets
  std::string quantize = "off";      // input switches, style switches, preset recalls: off, beat or bar
  // The performer's screen (`--control-monitor`): "" the panel over the
  // picture; "window" a window of its own beside the output; else the
  // monitor it goes fullscreen on (index or part of a name, as --monitor).
  std::string control_monitor;
  // Feedback to controllers (docs/guide.md, "Feedback")
  std::vector<std::string> osc_feedback;  // "HOST:PORT": every parameter change is sent there too (OSC, 0..1)
  // "HOST:PORT": another instance's OSC port; every control change applied here is forwarded there (Controls::add_osc_forward)
  std::vector<std::string> osc_forward;
  int oscquery_port = -1;            // OSCQuery over HTTP on 127.0.0.1; -1: none (live's default 9001; 0: a free one, logged); off without OSC
};

// What the frame loop reports after presenting each frame (tests read the pixels through `target`).
struct FrameReport {
  std::int64_t k = 0;         // output frame number
  double t = 0.0;             // cube time shown
  std::int64_t newest = -1;   // newest analysed frame when it was sliced
  render::RenderTarget* target = nullptr;
  std::optional<bool> freeze; // set by the callee to freeze or release from the next frame on
  bool quit = false;          // set by the callee to stop after this frame
  // A frame t lies on or next to stands in for one the source skipped
  // (live::CubeSlot::stands_in): there the picture holds the frame before.
  bool near_stand_in = false;
  int input = 0;     // live with an input bank: the input layer a shows (while a crossfade runs, the one it goes to)
  float input_fade = 0.0f;  // that crossfade's progress, 0 .. 1 (0: none runs)
  // Live with an input bank and a performer's screen: the cued input's
  // picture its preview shows (null: "nothing cued").
  const render::RenderTarget* cued = nullptr;
  // Live with a performer's screen: the pictures its layer a and layer b
  // previews show (null: none; with a bank, the shown input's layers).
  const render::RenderTarget* layer_a = nullptr;
  const render::RenderTarget* layer_b = nullptr;
  // What each --output got this frame, in the order given (null: no --output).
  const std::vector<render::RenderTarget*>* outputs = nullptr;
};

struct StageStats {
  std::string name;
  double median_ms = 0.0;
  double p95_ms = 0.0;
};

struct SessionStats {
  std::int64_t frames_in = 0;
  std::int64_t frames_out = 0;
  std::int64_t dropped = 0;
  // Frames the source skipped or the capture queue dropped, each stood in
  // for by the frame before (the cube keeps the source's time), and the
  // times the source's numbering restarted the cube's time base.
  std::int64_t stood_in = 0, time_base_restarts = 0;
  int lookahead_frames = 0;
  double render_fps = 0.0;      // output frames a second of slice + draw work (medians; the draw through its GL work), live and render alike
  double end_to_end_fps = 0.0;  // wall clock, first input to last output
  std::int64_t caught_up = 0;   // live: frames whose t was pulled forward to keep the latency
  std::int64_t held = 0;        // live: frames that waited for input (the look-ahead filling, an input gone quiet)
  std::int64_t switches = 0;    // style switches that took effect
  // Shot cuts the analysis found in the frames shown (at the render clock),
  // and the frames of the last few (live::Engine::kRecentCuts), oldest first.
  std::int64_t cuts = 0;
  std::vector<std::int64_t> cut_frames;
  std::int64_t input_switches = 0;  // live with an input bank: input switches that took effect (cut or crossfade)
  std::int64_t input_switch_held = 0;  // frames a switch waited for its input's look-ahead (the current picture shown)
  std::int64_t switches_superseded = 0;  // given up before ready: asked back, or replaced by another
  std::int64_t quality_changes = 0;  // adaptive quality: decisions made (live) or followed (render)
  int quality_level = 0;             // adaptive quality: the level at the end (0: full)
  std::int64_t recording_gaps = 0;   // live: frames missing from --record-input; render: stood in for
  double switch_ready_median_ms = 0.0, switch_ready_max_ms = 0.0;  // from a switch's request to its style ready
  std::string renderer;         // GL version and renderer
  // Controls: event arrival to the presentation of the frame that applied it (live).
  std::size_t control_latency_samples = 0;
  double control_latency_median_ms = 0.0, control_latency_p95_ms = 0.0;
  std::int64_t recorded_frames = 0, recording_dropped = 0;  // live --record-input
  std::int64_t camera_outages = 0;
  std::int64_t output_recorded = 0, output_record_dropped = 0;  // live --record-output
  std::int64_t missed_deadlines = 0;  // live: frames begun more than half a period late
  std::int64_t v4l2_out_written = 0, v4l2_out_dropped = 0;  // live --v4l2-out
  std::int64_t stream_out_written = 0, stream_out_dropped = 0, stream_out_reconnects = 0;  // --stream-out
  // The interval between presented frames (ShowOutputs::present): the frame loop's rhythm.
  std::int64_t frame_interval_samples = 0;
  double frame_interval_median_ms = 0.0, frame_interval_p95_ms = 0.0, frame_interval_max_ms = 0.0;
  std::uint64_t control_events = 0, control_bad = 0, control_coalesced = 0, control_dropped = 0;
  int width = 0, height = 0;
  std::vector<StageStats> stages;
  // What the style drew a frame: sprites and polygons (the impressionist's strokes are its sprites).
  std::int64_t drawn_median = 0, drawn_max = 0;
  std::string tempo_source = "none";  // what led the tempo clock at the end: none, tap, midi_clock, link, audio
  // live --audio-in: what the frame loop took of the sound (absent without one).
  struct Audio {
    std::uint64_t onsets = 0, beats = 0;  // in the blocks the frame loop took (at the render clock)
    double bpm = 0.0;                     // the last estimate (0: none)
    double confidence = 0.0;              // its confidence, 0..1
    std::uint64_t blocks = 0;             // blocks the frame loop took
    std::uint64_t dropped = 0;            // blocks the input's ring had no room for
    std::uint64_t reconnects = 0;         // times the device was (re)opened after a loss or a wait
    std::string device;                   // what was opened ("" if nothing ever was)
  };
  std::optional<Audio> audio;
};

struct SessionResult {
  int exit_code = 0;            // 0 ok, 2 bad input (message names it), 1 failure while running
  std::string error;            // one line
  SessionStats stats;
};

using FrameCallback = std::function<void(FrameReport&)>;

class Controls;
// Called once the run's controls exist, before the first frame (tests reach the router and OSC port).
using ControlsCallback = std::function<void(Controls&)>;

SessionResult run_render(const SessionOptions& options, const FrameCallback& on_frame = {},
                         const ControlsCallback& on_controls = {});
SessionResult run_live(const SessionOptions& options, const FrameCallback& on_frame = {},
                       const ControlsCallback& on_controls = {});

// Parses "WxH"; false if malformed or outside 16..8192.
bool parse_size(const std::string& text, int& width, int& height);

// The first camera there is (V4L2, then libcamera) as an input URI; empty if none.
std::string first_camera();
// The bundled recording `cubism` plays when no input is named (render; live
// when no camera is found): the street clip, else another, in
// $CUBISM_RECORDINGS when that is set, else in the shipped recordings
// (live::find_data: beside the installed program); "synth:ball" if none is there.
std::string default_input();

// Writes stats as JSON; returns an empty string or what went wrong.
std::string write_stats(const SessionStats& stats, const std::string& path);

}  // namespace cubism::app
