#include "controllers/presets.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <system_error>

#include <toml++/toml.h>

#include "controllers/text_file.hpp"
#include "live/data_paths.hpp"
#include "live/echo.hpp"

namespace cubism::controllers {
namespace {

std::string at(std::string_view name, const toml::source_region& where, std::string_view what) {
  return error_at(name, static_cast<long>(where.begin.line), static_cast<long>(where.begin.column), what);
}

std::string number_text(double value) {
  char text[32];
  std::snprintf(text, sizeof text, "%.17g", value);
  return text;
}

// A TOML value as the text ParamSet::parse_value reads.
bool value_text(const toml::node& node, std::string& out) {
  if (const auto* b = node.as_boolean()) out = b->get() ? "true" : "false";
  else if (const auto* i = node.as_integer()) out = std::to_string(i->get());
  else if (const auto* f = node.as_floating_point()) out = number_text(f->get());
  else if (const auto* s = node.as_string()) out = s->get();
  else return false;
  return true;
}

bool valid_preset_name(std::string_view name) {
  if (name.empty() || name.size() > 60 || name.front() == '.' || name.front() == ' ') return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_' ||
           c == '.' || c == ' ';
  });
}

}  // namespace

std::string parse_preset(std::string_view text, std::string_view source, const live::ParamSet& params, Preset& out) {
  if (std::string error = check_toml_headers(text, source); !error.empty()) return error;
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    return at(source, e.source(), library_message(e.description()));
  }
  Preset parsed;
  parsed.name = std::filesystem::path(std::string(source)).stem().string();
  for (const auto& [key, node] : root) {
    const std::string_view k = key.str();
    if (k == "style") {
      const auto* s = node.as_string();
      if (!s) return at(source, node.source(), "`style` must be a string");
      parsed.style = s->get();
    } else if (k == "fade") {
      const std::optional<double> fade = node.value<double>();
      if (!fade || !(*fade >= 0.0 && *fade <= 600.0)) return at(source, node.source(), "`fade` must be seconds, 0..600");
      parsed.fade_seconds = *fade;
    } else if (k != "params") {
      return at(source, key.source(), "unknown key `" + live::shortened(k) + "` (style, fade, [params])");
    }
  }
  if (parsed.style.empty()) return at(source, root.source(), "a preset needs `style = \"...\"`");
  const toml::table* values = root["params"].as_table();
  if (!values) return at(source, root.source(), "a preset needs a [params] table");
  const std::string prefix = parsed.style + ".";
  for (const auto& [key, node] : *values) {
    const std::string name(key.str());
    // The style's own, or the shared mix and post controls (a look may set the crossfader or the saturation).
    if (name.rfind(prefix, 0) != 0 && name.rfind("mix.", 0) != 0 && name.rfind("post.", 0) != 0)
      return at(source, key.source(),
                "`" + live::shortened(name) + "` is not a parameter of style " + live::shortened(parsed.style) + " (nor mix.*, post.*)");
    if (!params.find(name)) return at(source, key.source(), "unknown parameter `" + live::shortened(name) + "`");
    std::string value;
    if (!value_text(node, value)) return at(source, node.source(), name + ": expected a number, true/false or a name");
    // No value's text (a number, a choice's name) is this long: said here, quoted short.
    if (value.size() > kQuotedValueLimit)
      return at(source, node.source(), name + ": \"" + live::shortened(value) + "\" is not one of its values");
    live::ParamId id = -1;
    double v = 0.0;
    if (std::string error = params.parse_value(name, value, id, v); !error.empty())
      return at(source, key.source(), error);
    parsed.values.emplace_back(id, v);
  }
  std::sort(parsed.values.begin(), parsed.values.end());  // declaration order, whatever the file's
  out = std::move(parsed);
  return "";
}

namespace {

// `text` as a TOML basic string: quotes, backslashes and control characters escaped.
std::string toml_quoted(std::string_view text) {
  std::string out = "\"";
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (byte < 0x20 || byte == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof escaped, "\\u%04x", byte);
      out += escaped;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

}  // namespace

std::string format_preset(const Preset& preset, const live::ParamSet& params) {
  std::ostringstream o;
  o << "# Cubism preset (docs/formats.md)\n";
  o << "style = " << toml_quoted(preset.style) << "\n";
  o << "fade = " << number_text(preset.fade_seconds) << "\n\n[params]\n";
  for (const auto& [id, value] : preset.values) {
    const live::ParamSpec& spec = params.spec(id);
    o << "\"" << spec.name << "\" = ";
    switch (spec.type) {
      case live::ParamType::boolean: o << (value != 0.0 ? "true" : "false"); break;
      case live::ParamType::choice: o << "\"" << params.format(id, value) << "\""; break;
      case live::ParamType::integer: o << static_cast<long long>(value); break;
      case live::ParamType::real: {
        std::string text = number_text(value);
        if (text.find_first_of(".eEn") == std::string::npos) text += ".0";  // stays a float in TOML
        o << text;
        break;
      }
    }
    o << "\n";
  }
  return o.str();
}

Preset capture_preset(std::string name, std::string style, const live::ParamSet& params, double fade_seconds) {
  Preset preset;
  preset.name = std::move(name);
  preset.style = std::move(style);
  preset.fade_seconds = fade_seconds;
  const std::string prefix = preset.style + ".";
  for (live::ParamId id = 0; id < static_cast<live::ParamId>(params.size()); ++id)
    if (params.spec(id).name.rfind(prefix, 0) == 0) preset.values.emplace_back(id, params.value(id));
  return preset;
}

std::filesystem::path default_presets_folder() {
  if (const char* xdg = std::getenv("XDG_CONFIG_HOME"); xdg && *xdg)
    return std::filesystem::path(xdg) / "cubism" / "presets";
  const char* home = std::getenv("HOME");
  return std::filesystem::path(home && *home ? home : ".") / ".config" / "cubism" / "presets";
}

std::filesystem::path shipped_presets_folder(const std::filesystem::path& program) {
  for (const std::filesystem::path& place : live::data_search("presets", program)) {
    std::error_code ec;
    if (std::filesystem::is_directory(place, ec)) return place;
  }
  return {};
}

std::vector<std::filesystem::path> preset_search(const std::filesystem::path& given) {
  if (!given.empty()) return {given};
  std::vector<std::filesystem::path> folders{default_presets_folder()};
  if (std::filesystem::path shipped = shipped_presets_folder(); !shipped.empty()) folders.push_back(std::move(shipped));
  return folders;
}

std::string PresetLibrary::open(const std::filesystem::path& folder, std::string style, const live::ParamSet& params) {
  return open(std::vector<std::filesystem::path>{folder}, std::move(style), params);
}

std::string PresetLibrary::open(std::vector<std::filesystem::path> folders, std::string style, const live::ParamSet& params) {
  folders_ = std::move(folders);
  style_ = std::move(style);
  presets_.clear();
  skipped_.clear();
  ++version_;
  std::string errors = reload(params);
  sort_and_name();
  return errors;
}

std::string PresetLibrary::reload(const live::ParamSet& params) {
  std::string errors;
  bool changed = false;
  for (std::size_t rank = 0; rank < folders_.size(); ++rank) {
    std::error_code ec;
    if (!std::filesystem::is_directory(folders_[rank], ec)) continue;
    // Stepped with an error code: a folder that vanishes midway ends the look, never throws.
    for (std::filesystem::directory_iterator it(folders_[rank], ec), end; !ec && it != end; it.increment(ec)) {
      const std::filesystem::directory_entry& item = *it;
      std::error_code item_ec;  // one file's trouble is that file's, not the folder's
      if (item.path().extension() != ".toml" || !item.is_regular_file(item_ec)) continue;
      const auto stamp = std::filesystem::last_write_time(item.path(), item_ec);
      auto known = std::find_if(presets_.begin(), presets_.end(), [&](const Entry& e) { return e.file == item.path(); });
      if (known != presets_.end() && known->stamp == stamp) continue;
      auto skipped = std::find_if(skipped_.begin(), skipped_.end(), [&](const Skipped& s) { return s.file == item.path(); });
      if (skipped != skipped_.end() && skipped->stamp == stamp) continue;
      std::string text;
      Preset preset;
      std::string error = read_text_file(item.path(), text);
      if (error.empty()) error = parse_preset(text, item.path().string(), params, preset);
      if (!error.empty() && known != presets_.end()) {
        known->stamp = stamp;  // said once; the last good version stays
        if (error != known->last_error) errors += (errors.empty() ? "" : "\n") + error + " (the last good version stays)";
        known->last_error = error;
        continue;
      }
      if (!error.empty() || preset.style != style_) {  // malformed (said once), or another style's preset
        if (!error.empty() && (skipped == skipped_.end() || skipped->error != error))
          errors += (errors.empty() ? "" : "\n") + error;
        if (skipped == skipped_.end()) skipped_.push_back({item.path(), stamp, error});
        else skipped->stamp = stamp, skipped->error = error;
        continue;
      }
      if (skipped != skipped_.end()) skipped_.erase(skipped);
      if (known != presets_.end()) {
        known->preset = std::move(preset);
        known->stamp = stamp;
        known->last_error.clear();
      } else {
        presets_.push_back({std::move(preset), item.path(), stamp, {}, rank});
      }
      changed = true;
    }
  }
  if (changed) {
    ++version_;
    sort_and_name();
  }
  return errors;
}

void PresetLibrary::sort_and_name() {
  std::sort(presets_.begin(), presets_.end(), [](const Entry& a, const Entry& b) {
    return a.preset.name != b.preset.name ? a.preset.name < b.preset.name : a.rank < b.rank;
  });
  names_.clear();
  listed_.clear();
  for (std::size_t i = 0; i < presets_.size(); ++i) {
    if (!names_.empty() && names_.back() == presets_[i].preset.name) continue;  // hidden by an earlier folder's
    names_.push_back(presets_[i].preset.name);
    listed_.push_back(i);
  }
}

std::filesystem::path PresetLibrary::file_of(std::string_view name) const {
  for (std::size_t i : listed_)
    if (presets_[i].preset.name == name) return presets_[i].file;
  return {};
}

std::string PresetLibrary::problem(std::string_view name) const {
  for (const Skipped& s : skipped_)
    if (!s.error.empty() && s.file.stem().string() == name) return s.error;
  return "";
}

const Preset* PresetLibrary::find(std::string_view name) const {
  for (std::size_t i : listed_)
    if (presets_[i].preset.name == name) return &presets_[i].preset;
  return nullptr;
}

std::string PresetLibrary::save(const std::string& name, const live::ParamSet& params, double fade_seconds) {
  if (!valid_preset_name(name))
    return "preset name \"" + name + "\": use letters, digits, spaces, - _ . (at most 60, not starting with . or a space)";
  Preset preset = capture_preset(name, style_, params, fade_seconds);
  if (folders_.empty()) return "preset " + name + ": no presets folder";
  const std::filesystem::path file = folder() / (name + ".toml");
  if (std::string error = write_text_file_atomically(file, format_preset(preset, params)); !error.empty()) return error;
  std::error_code ec;
  const auto stamp = std::filesystem::last_write_time(file, ec);
  auto known = std::find_if(presets_.begin(), presets_.end(), [&](const Entry& e) { return e.file == file; });
  if (known != presets_.end()) *known = {std::move(preset), file, stamp, {}};
  else presets_.push_back({std::move(preset), file, stamp, {}, 0});
  std::erase_if(skipped_, [&](const Skipped& s) { return s.file == file; });
  ++version_;
  sort_and_name();
  return "";
}

}  // namespace cubism::controllers
