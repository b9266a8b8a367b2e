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

// The presets shipped with the program (the repository's presets/): beside
// the program when installed (PREFIX/bin/cubism finds PREFIX/share/cubism/presets),
// else, run from the build tree, in the source folder, else under
// $XDG_DATA_DIRS (live::data_search); empty when none is there.
// `program`: the running program's path (empty: /proc/self/exe).
std::filesystem::path shipped_presets_folder(const std::filesystem::path& program = {});

// Where presets are looked for, first folder first (a preset there hides a
// shipped one of the same name; saves go to the first): the folder given
// (--presets, a deck's or an installation's) alone, or with none given the
// user's (default_presets_folder) and then the shipped ones.
std::vector<std::filesystem::path> preset_search(const std::filesystem::path& given);

// The presets of one style in a folder (or a search list of folders: see
// preset_search), sorted by name. A value type: the thread that watches the
// folders works on its own copy and hands copies over.
class PresetLibrary {
 public:
  // Reads every *.toml of `style` in `folder` (which need not exist yet).
  // Returns "" or one line per malformed file; those are left out.
  std::string open(const std::filesystem::path& folder, std::string style, const live::ParamSet& params);
  // The same over several folders (none need exist): of two presets of one
  // name, the one in the earlier folder is the one listed and recalled.
  std::string open(std::vector<std::filesystem::path> folders, std::string style, const live::ParamSet& params);
  // Rereads files that changed since the last look (files of other styles and
  // malformed ones are looked at again only when they change); a malformed one
  // keeps the last good version of that preset. Returns "" or the new errors.
  // Reads only the parameters' declarations, not their values: any thread may
  // call it on its own library while the frame loop runs.
  std::string reload(const live::ParamSet& params);
  // Increments whenever the presets (names or values) change.
  std::uint64_t version() const { return version_; }

  const std::vector<std::string>& names() const { return names_; }
  // The preset listed under `name` (the earliest folder's), or nullptr.
  const Preset* find(std::string_view name) const;
  // The file it was read from (empty when there is no such preset).
  std::filesystem::path file_of(std::string_view name) const;
  // Why the file of preset `name` holds no preset (its one-line error), or ""
  // when there is no such file or it is good: what a recall that finds
  // nothing says instead of "no preset".
  std::string problem(std::string_view name) const;
  // The n-th preset by name (keys 1..9), or nullptr.
  const Preset* at(std::size_t index) const {
    return index < listed_.size() ? &presets_[listed_[index]].preset : nullptr;
  }
  // Captures the style's current values as `name` and writes folder()/name.toml atomically.
  std::string save(const std::string& name, const live::ParamSet& params, double fade_seconds);
  // The first folder searched (where saves go); empty before open.
  const std::filesystem::path& folder() const { return folders_.empty() ? no_folder_ : folders_.front(); }
  const std::vector<std::filesystem::path>& folders() const { return folders_; }
  const std::string& style() const { return style_; }

 private:
  struct Entry {
    Preset preset;
    std::filesystem::path file;
    std::filesystem::file_time_type stamp{};
    std::string last_error;
    std::size_t rank = 0;  // its folder's place in folders_
  };
  void sort_and_name();

  std::vector<std::filesystem::path> folders_;
  inline static const std::filesystem::path no_folder_{};
  std::vector<std::size_t> listed_;  // presets_ by name, one a name: the earliest folder's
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
