// Reading a deck. See deck.hpp.
#include "app/deck.hpp"

#include <charconv>

#include "app/config_reader.hpp"
#include "app/input_bank.hpp"
#include "capture/clip_transport.hpp"
#include "controllers/presets.hpp"
#include "controllers/text_file.hpp"
#include "live/all_params.hpp"

// The keys of a [transport] table (a scene's own keys of it likewise).
#define DECK_TRANSPORT_KEYS "loop", "transport", "playing", "speed", "loop_in", "loop_out", "cues"

namespace cubism::app {

namespace {

// [transport], or a scene's own keys of it: "" or what is wrong.
std::string read_transport(const config::Reader& r, const toml::table& table, std::string_view name,
                           DeckTransport& out) {
  if (std::string e = r.boolean(table, name, "loop", out.loop); !e.empty()) return e;
  auto maybe_boolean = [&](std::string_view key, std::optional<bool>& into) -> std::string {
    bool value = into.value_or(true);
    if (!table.get(key)) return {};
    if (std::string e = r.boolean(table, name, key, value); !e.empty()) return e;
    into = value;
    return {};
  };
  auto maybe_number = [&](std::string_view key, config::Range range, std::optional<double>& into) -> std::string {
    double value = 0.0;
    if (!table.get(key)) return {};
    if (std::string e = r.number(table, name, key, range, value); !e.empty()) return e;
    into = value;
    return {};
  };
  constexpr double kMostFrames = 1e9;
  if (std::string e = maybe_boolean("transport", out.enabled); !e.empty()) return e;
  if (std::string e = maybe_boolean("playing", out.playing); !e.empty()) return e;
  if (std::string e = maybe_number("speed", {-2.0, 2.0}, out.speed); !e.empty()) return e;
  if (std::string e = maybe_number("loop_in", {0.0, kMostFrames}, out.loop_in); !e.empty()) return e;
  if (std::string e = maybe_number("loop_out", {0.0, kMostFrames}, out.loop_out); !e.empty()) return e;
  if (const toml::node* node = table.get("cues")) {
    const toml::array* list = node->as_array();
    const std::string key = config::Reader::key_name(name, "cues");
    if (!list) return r.at(node->source(), key + ": expected a list of clip frames");
    if (list->size() > static_cast<std::size_t>(capture::ClipTransport::kCues))
      return r.at(node->source(), key + ": " + std::to_string(list->size()) + " cue points, at most " +
                                      std::to_string(capture::ClipTransport::kCues));
    std::vector<double> cues;
    for (const toml::node& item : *list) {
      const std::optional<double> value = item.value<double>();
      if (!value || !(item.is_integer() || item.is_floating_point()) || !(*value >= 0.0 && *value <= kMostFrames))
        return r.at(item.source(), key + ": expected clip frames (numbers, 0 or more)");
      cues.push_back(*value);
    }
    out.cues = std::move(cues);
  }
  return {};
}

}  // namespace

std::string parse_deck(std::string_view text, std::string_view name, const std::filesystem::path& folder,
                       const std::filesystem::path& presets_folder, Deck& out) {
  toml::table root;
  if (std::string error = config::parse_file(text, name, root); !error.empty()) return error;
  const config::Reader r(name, folder);
  Deck deck;
  if (std::string e = r.known_keys(root, "the deck", {"transport", "scene"}); !e.empty()) return e;
  if (const toml::node* node = root.get("transport")) {
    const toml::table* table = node->as_table();
    if (!table) return r.at(node->source(), "[transport] must be a table");
    if (std::string e = r.known_keys(*table, "transport", {DECK_TRANSPORT_KEYS});
        !e.empty())
      return e;
    if (std::string e = read_transport(r, *table, "transport", deck.transport); !e.empty()) return e;
  }
  const toml::node* scenes = root.get("scene");
  if (!scenes) return controllers::error_at(name, 1, 1, "no scenes ([[scene]] with input and style)");
  const toml::array* list = scenes->as_array();
  if (!list || !list->is_array_of_tables() || list->empty())
    return r.at(scenes->source(), "scene: expected [[scene]] tables");
  live::AllParams all;  // every parameter a scene's `set` may name, once: a deck's the bank's too
  declare_bank_params(all.params);
  const std::filesystem::path& presets = presets_folder;  // empty: the user's, then the shipped (read_scene)
  for (const toml::node& item : *list) {
    DeckScene scene;
    scene.transport = deck.transport;
    const toml::table& table = *item.as_table();
    const std::size_t number = deck.scenes.size() + 1;
    if (std::string e = config::read_scene(r, table, number, all, presets, false,
                                          {DECK_TRANSPORT_KEYS}, scene.config); !e.empty())
      return e;
    if (std::string e = read_transport(r, table, "scene " + std::to_string(number), scene.transport); !e.empty())
      return e;
    split_bank_sets(scene.config.sets, scene.bank_sets);
    // The names triggers use: unique, and not a number (that is an input's index).
    const std::string& scene_name = scene.config.name;
    int unused = 0;
    const auto [end, ec] = std::from_chars(scene_name.data(), scene_name.data() + scene_name.size(), unused);
    if (table.get("name") && ec == std::errc() && end == scene_name.data() + scene_name.size())
      return r.at(table.get("name")->source(), "scene " + std::to_string(number) + ".name: \"" +
                                                   live::shortened(scene_name) + "\" is a number (inputs are called by number anyway)");
    for (const DeckScene& other : deck.scenes)
      if (other.config.name == scene_name)
        return r.at(table.source(), "scene " + std::to_string(number) + ": the name \"" + live::shortened(scene_name) +
                                        "\" is taken by an earlier scene");
    deck.scenes.push_back(std::move(scene));
  }
  out = std::move(deck);
  return {};
}

std::string load_deck(const std::filesystem::path& path, const std::filesystem::path& presets_folder, Deck& out) {
  std::string text;
  if (std::string error = controllers::read_text_file(path, text); !error.empty()) return error;
  return parse_deck(text, path.string(), path.parent_path(), presets_folder, out);
}

std::optional<std::size_t> find_deck_input(const std::vector<DeckScene>& scenes, std::string_view target) {
  std::size_t number = 0;
  const auto [end, ec] = std::from_chars(target.data(), target.data() + target.size(), number);
  if (!target.empty() && ec == std::errc() && end == target.data() + target.size())
    return number < scenes.size() ? std::optional<std::size_t>(number) : std::nullopt;
  for (std::size_t i = 0; i < scenes.size(); ++i)
    if (scenes[i].config.name == target) return i;
  for (std::size_t i = 0; i < scenes.size(); ++i)
    if (scenes[i].config.input == target) return i;
  return std::nullopt;
}

}  // namespace cubism::app
