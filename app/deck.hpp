// A deck (`cubism live --deck FILE.toml`): the inputs of a live show, each a
// scene as an installation's playlist has them (its input, styles, preset
// and `set`), triggered by the performer instead of a clock. docs/formats.md
// ("Decks") shows a whole file; in short:
//
//   [transport]                  # what every file input does (item by item below)
//   loop = true                  # a file plays round (false: its last frame holds)
//   transport = true             # every file input through its own clip transport
//                                # (capture/clip_transport.hpp); unset: `--transport` says
//   playing = true               # under the transport: it plays (false: holds its first frame)
//   speed = 1.0                  # clip frames a cube frame, -2 .. 2
//   loop_in = 0                  # the loop's first clip frame (clip frames, from 0)
//   loop_out = 99                # its last (past the clip's end: its last frame)
//   cues = [0, 50]               # cue points 0, 1, ... at these clip frames
//
//   [[scene]]                    # input 0
//   name = "street"              # what /cubism/input NAME and the bindings' target call it
//   input = "street.mp4"         # any input URI; relative paths from the deck's folder
//   style = "mosaic"
//   style_b = "voronoi"          # optional: layer b
//   preset = "calm"              # optional: a preset of the style
//   shards = "set.json"          # optional: a shard set
//   set = ["mosaic.zoom=1.2"]    # optional: NAME=VALUE, after the preset; also the bank's
//                                #   mix.input_fade and mix.quantize: the switch into this scene
//   camera_size = "1280x720"     # a camera's mode: the nearest it has
//   camera_fps = 30
//   loop = false                 # optional: this scene's own [transport] keys
//   speed = -1.0                 #   (any of them: transport, playing, speed, loop_in, ...)
//
// The [[scene]] keys are read by the installation's reader (app/config_reader.hpp):
// the same checks, the same one-line messages "FILE:LINE:COLUMN: what".
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "app/install_config.hpp"

namespace cubism::app {

// What a scene's file input does. `loop` plays it round without the
// transport; under the transport (`enabled`) the play always wraps within
// its loop points and the rest says how it starts: the transport.*
// parameters of its scene (loop points in clip frames, made fractions of
// the clip once it is decoded) and its cue points. Unset keys: the
// parameters' defaults (or the scene's `set`).
struct DeckTransport {
  bool loop = true;  // a file input plays round (false: once through, then its last frame holds)
  std::optional<bool> enabled;  // `transport = true|false`; unset: `--transport` says
  std::optional<bool> playing;
  std::optional<double> speed;
  std::optional<double> loop_in, loop_out;  // clip frames
  std::optional<std::vector<double>> cues;  // clip frames, cue point 0 first
};


struct DeckScene {
  SceneConfig config;       // duration unused: a live show triggers its scenes
  DeckTransport transport;  // the deck's [transport], with the scene's own keys over it
  // Its `set`'s mix.input_fade and mix.quantize (not in config.sets): a
  // switch into this scene crossfades and waits as they say (app/input_bank.hpp).
  std::vector<std::string> bank_sets;
};

struct Deck {
  DeckTransport transport;
  std::vector<DeckScene> scenes;  // input 0, 1, ...
};

// Parses and checks a deck's `text` (named `name` in messages, relative paths
// from `folder`, presets from `presets_folder`, empty: the XDG default).
// "" or "NAME:LINE:COLUMN: what".
std::string parse_deck(std::string_view text, std::string_view name, const std::filesystem::path& folder,
                       const std::filesystem::path& presets_folder, Deck& out);
std::string load_deck(const std::filesystem::path& path, const std::filesystem::path& presets_folder, Deck& out);

// The input a trigger's target names: "N" (its number) or a scene's name, or
// its input as written; nullopt if none.
std::optional<std::size_t> find_deck_input(const std::vector<DeckScene>& scenes, std::string_view target);

}  // namespace cubism::app
