// Reading a TOML configuration the way the installation's and the deck's
// files are read: each table's keys checked against the ones it may hold,
// each value against its type and range, messages "FILE:LINE:COLUMN: what".
// Shared by app/install_config.cpp and app/deck.cpp.
#pragma once

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <toml++/toml.h>

#include "app/install_config.hpp"
#include "controllers/text_file.hpp"
#include "live/echo.hpp"

namespace cubism::live {
struct AllParams;
}

namespace cubism::app::config {

// The ranges of the configs' real numbers, for a file and for a config made in code.
struct Range {
  double low, high;
};
inline constexpr Range kFps{1.0, 240.0}, kCrossfade{0.0, 600.0}, kWatch{0.1, 3600.0}, kDuration{0.04, 7 * 24 * 3600.0},
    kCameraFps{1.0, 1000.0};

// "" or "NAME: VALUE is outside LOW .. HIGH"; NaN is outside every range.
inline std::string outside(std::string_view name, double value, Range range) {
  if (value >= range.low && value <= range.high) return {};
  char text[160];
  std::snprintf(text, sizeof text, ": %.10g is outside %.10g .. %.10g", value, range.low, range.high);
  return std::string(name) + text;
}

class Reader {
 public:
  Reader(std::string_view name, const std::filesystem::path& folder) : name_(name), folder_(folder) {}

  std::string at(const toml::source_region& where, std::string_view what) const {
    return controllers::error_at(name_, static_cast<long>(where.begin.line), static_cast<long>(where.begin.column),
                                 what);
  }

  // Every key of `table` is one of `known`.
  std::string known_keys(const toml::table& table, std::string_view table_name,
                         std::initializer_list<std::string_view> known) const {
    return known_keys(table, table_name, std::vector<std::string_view>(known));
  }
  std::string known_keys(const toml::table& table, std::string_view table_name,
                         const std::vector<std::string_view>& known) const {
    for (const auto& [key, value] : table) {
      if (std::find(known.begin(), known.end(), key.str()) != known.end()) continue;
      std::string list;
      for (std::string_view k : known) list += (list.empty() ? "" : ", ") + std::string(k);
      return at(key.source(), std::string(table_name) + ": unknown key \"" + live::shortened(key.str()) + "\" (known: " +
                                  list + ")");
    }
    return {};
  }

  std::string boolean(const toml::table& table, std::string_view table_name, std::string_view key, bool& out) const {
    const toml::node* node = table.get(key);
    if (!node) return {};
    if (!node->is_boolean()) return at(node->source(), key_name(table_name, key) + ": expected true or false");
    out = node->as_boolean()->get();
    return {};
  }

  std::string text(const toml::table& table, std::string_view table_name, std::string_view key, std::string& out) const {
    const toml::node* node = table.get(key);
    if (!node) return {};
    if (!node->is_string()) return at(node->source(), key_name(table_name, key) + ": expected a string");
    out = node->as_string()->get();
    return {};
  }

  std::string number(const toml::table& table, std::string_view table_name, std::string_view key, Range range,
                     double& out) const {
    const toml::node* node = table.get(key);
    if (!node) return {};
    const std::optional<double> value = node->value<double>();
    if (!value || !(node->is_integer() || node->is_floating_point()))
      return at(node->source(), key_name(table_name, key) + ": expected a number");
    if (std::string e = outside(key_name(table_name, key), *value, range); !e.empty()) return at(node->source(), e);
    out = *value;
    return {};
  }

  std::string whole(const toml::table& table, std::string_view table_name, std::string_view key, std::int64_t low,
                    std::int64_t high, std::int64_t& out) const {
    const toml::node* node = table.get(key);
    if (!node) return {};
    if (!node->is_integer()) return at(node->source(), key_name(table_name, key) + ": expected a whole number");
    const std::int64_t value = node->as_integer()->get();
    if (value < low || value > high)
      return at(node->source(), key_name(table_name, key) + ": " + std::to_string(value) + " is outside " +
                                    std::to_string(low) + " .. " + std::to_string(high));
    out = value;
    return {};
  }

  // A path as written, taken from the config's folder when relative.
  std::string path(const std::string& written) const {
    if (written.empty()) return written;
    const std::filesystem::path p(written);
    return p.is_absolute() ? written : (folder_ / p).lexically_normal().string();
  }

  static std::string key_name(std::string_view table_name, std::string_view key) {
    return std::string(table_name) + "." + std::string(key);
  }

 private:
  std::string name_;
  std::filesystem::path folder_;
};

// A file's `text` (called `name` in messages) as TOML into `root`: "" or
// "NAME:LINE:COLUMN: what" (a malformed [header] first, then the parser's own).
std::string parse_file(std::string_view text, std::string_view name, toml::table& root);

// One [[scene]] table (scene `number`, from 1): the installation's keys
// (name, input, style, style_b, preset, shards, set, camera_size,
// camera_fps), `duration` where `with_duration` (required there, unknown
// otherwise), and `extra_keys` the caller reads itself. Styles, parameters,
// presets (in `presets_folder`; empty: controllers::preset_search) and file inputs are checked against what exists.
std::string read_scene(const Reader& r, const toml::table& table, std::size_t number, live::AllParams& all,
                       const std::filesystem::path& presets_folder, bool with_duration,
                       std::initializer_list<std::string_view> extra_keys, SceneConfig& scene);

}  // namespace cubism::app::config
