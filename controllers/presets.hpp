#pragma once
// Presets: a style's parameters saved under a name, recalled from the GUI,
// a MIDI note, OSC or a key, with a crossfade from the current values.
// One TOML file per preset in a presets folder (by default under the XDG
// config directory):
//
//   # Cubism preset
//   style = "mosaic"
//   fade = 2.0                  # seconds: the crossfade when recalled without a time
//
//   [params]
//   "mosaic.zoom" = 1.25
//   "mosaic.zoom.var" = 0.1
//   "mosaic.texture" = "border" # a choice by name; booleans are true / false
//
// A malformed preset gets one message with its line and column; a preset
// that was good before stays in force under its name.
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "live/param_set.hpp"

namespace cubism::controllers {

struct Preset {
  std::string name;            // the file's stem
  std::string style;
  double fade_seconds = 0.0;   // default crossfade on recall
  std::vector<std::pair<live::ParamId, double>> values;  // in declaration order
};

// "" and `out`, or "NAME:LINE:COLUMN: what" (unknown parameter, value out of
// range, a parameter of another style, ...). `out` is untouched on failure.
std::string parse_preset(std::string_view text, std::string_view source, const live::ParamSet& params, Preset& out);
// The TOML text of `preset` (values by name; choices by their names).
std::string format_preset(const Preset& preset, const live::ParamSet& params);
// The current values of every parameter of `style` ("style.*").
Preset capture_preset(std::string name, std::string style, const live::ParamSet& params, double fade_seconds);

// $XDG_CONFIG_HOME/cubism/presets, else ~/.config/cubism/presets.
std::filesystem::path default_presets_folder();

// The presets of one style in a folder, sorted by name. A value type: the
// thread that watches the folder works on its own copy and hands copies over.
class PresetLibrary {
 public:
  // Reads every *.toml of `style` in `folder` (which need not exist yet).
  // Returns "" or one line per malformed file; those are left out.
  std::string open(const std::filesystem::path& folder, std::string style, const live::ParamSet& params);
  // Rereads files that changed since the last look (files of other styles and
  // malformed ones are looked at again only when they change); a malformed one
  // keeps the last good version of that preset. Returns "" or the new errors.
  // Reads only the parameters' declarations, not their values: any thread may
  // call it on its own library while the frame loop runs.
  std::string reload(const live::ParamSet& params);
  // Increments whenever the presets (names or values) change.
  std::uint64_t version() const { return version_; }

  const std::vector<std::string>& names() const { return names_; }
  const Preset* find(std::string_view name) const;
  // Why the file of preset `name` holds no preset (its one-line error), or ""
  // when there is no such file or it is good: what a recall that finds
  // nothing says instead of "no preset".
  std::string problem(std::string_view name) const;
  // The n-th preset by name (keys 1..9), or nullptr.
  const Preset* at(std::size_t index) const { return index < presets_.size() ? &presets_[index].preset : nullptr; }
  // Captures the style's current values as `name` and writes folder/name.toml atomically.
  std::string save(const std::string& name, const live::ParamSet& params, double fade_seconds);
  const std::filesystem::path& folder() const { return folder_; }
  const std::string& style() const { return style_; }

 private:
  struct Entry {
    Preset preset;
    std::filesystem::path file;
    std::filesystem::file_time_type stamp{};
    std::string last_error;
  };
  void sort_and_name();

  std::filesystem::path folder_;
  std::string style_;
  std::vector<Entry> presets_;
  std::vector<std::string> names_;
  struct Skipped {  // a file that holds no preset of this style: never good, or another style's
    std::filesystem::path file;
    std::filesystem::file_time_type stamp{};
    std::string error;  // empty: another style's preset
  };
  std::vector<Skipped> skipped_;
  std::uint64_t version_ = 0;
};

}  // namespace cubism::controllers
