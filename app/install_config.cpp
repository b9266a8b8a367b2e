// Reading an installation's TOML: each table's keys checked against the
// ones it may hold, each value against its type and range, and then what
// the values name (styles, parameters, presets, files) against what exists.
#include "app/install_config.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <memory>

#include <toml++/toml.h>

#include "app/config_reader.hpp"
#include "app/session.hpp"
#include "capture/frame_source.hpp"
#include "controllers/osc_feedback.hpp"
#include "controllers/presets.hpp"
#include "controllers/text_file.hpp"
#include "live/all_params.hpp"
#include "live/echo.hpp"
#include "live/style.hpp"
#include "render/fit.hpp"
#include "render/mapping.hpp"
#include "render/stream_url.hpp"

namespace cubism::app {

namespace {

// The reader, the ranges and the scene tables are shared with the deck (app/config_reader.hpp).
using namespace config;

// "HH:MM" -> minutes after midnight, or -1.
int parse_clock(std::string_view text) {
  if (text.size() != 5 || text[2] != ':') return -1;
  auto digit = [&](std::size_t i) { return text[i] >= '0' && text[i] <= '9' ? text[i] - '0' : -100; };
  const int hours = digit(0) * 10 + digit(1), minutes = digit(3) * 10 + digit(4);
  if (hours < 0 || hours > 24 || minutes < 0 || minutes > 59 || (hours == 24 && minutes != 0)) return -1;
  return hours * 60 + minutes;
}

constexpr std::array<std::string_view, 7> kDays = {"mon", "tue", "wed", "thu", "fri", "sat", "sun"};

bool known_style(const std::string& name) {
  const auto& catalog = live::style_catalog();
  return std::any_of(catalog.begin(), catalog.end(), [&](const live::StyleEntry& e) { return e.name == name; });
}

}  // namespace

namespace config {

std::string parse_file(std::string_view text, std::string_view name, toml::table& root) {
  if (std::string error = controllers::check_toml_headers(text, name); !error.empty()) return error;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    return controllers::error_at(name, static_cast<long>(e.source().begin.line),
                                 static_cast<long>(e.source().begin.column), controllers::library_message(e.description()));
  }
  return {};
}

std::string read_scene(const Reader& r, const toml::table& table, std::size_t number, live::AllParams& all,
                       const std::filesystem::path& presets_folder, bool with_duration,
                       std::initializer_list<std::string_view> extra_keys, SceneConfig& scene) {
  const std::string name = "scene " + std::to_string(number);
  std::vector<std::string_view> known = {"name", "input", "style", "style_b", "preset", "shards", "set",
                                         "camera_size", "camera_fps"};
  if (with_duration) known.push_back("duration");
  known.insert(known.end(), extra_keys.begin(), extra_keys.end());
  if (std::string e = r.known_keys(table, name, known); !e.empty()) return e;
  for (auto [key, out] : {std::pair{"name", &scene.name}, {"input", &scene.input}, {"style", &scene.style},
                          {"style_b", &scene.style_b}, {"preset", &scene.preset}, {"shards", &scene.shards}})
    if (std::string e = r.text(table, name, key, *out); !e.empty()) return e;
  if (scene.name.empty()) scene.name = name;
  if (!table.get("input")) return r.at(table.source(), name + ": no input (input = \"URI\")");
  if (with_duration && !table.get("duration")) return r.at(table.source(), name + ": no duration (duration = SECONDS)");
  if (std::string e = r.number(table, name, "duration", kDuration, scene.duration); !e.empty()) return e;
  if (std::string e = r.text(table, name, "camera_size", scene.camera_size); !e.empty()) return e;
  if (int w = 0, h = 0; !parse_size(scene.camera_size, w, h))
    return r.at(table.get("camera_size")->source(),
                name + ".camera_size: \"" + live::shortened(scene.camera_size) + "\" is not WxH");
  if (std::string e = r.number(table, name, "camera_fps", kCameraFps, scene.camera_fps); !e.empty()) return e;
  if (!known_style(scene.style))
    return r.at(table.get("style")->source(),
                name + ".style: unknown style \"" + live::shortened(scene.style) + "\" (known: " + live::style_names() + ")");
  if (!scene.style_b.empty() && !known_style(scene.style_b))
    return r.at(table.get("style_b")->source(),
                name + ".style_b: unknown style \"" + live::shortened(scene.style_b) + "\" (known: " +
                    live::style_names() + ")");
  // The input: a scheme the project knows, well formed; a file must be there.
  const toml::node& input_node = *table.get("input");
  const bool is_uri = scene.input.find(':') != std::string::npos && scene.input.rfind("file:", 0) != 0;
  if (is_uri) {
    capture::SourceOptions options;
    std::string error;
    if (scene.input.rfind("synth:", 0) == 0 && !capture::make_source(scene.input, options, error))
      return r.at(input_node.source(), name + ".input: " + live::shortened(error, 2 * controllers::kQuotedValueLimit));
  } else {
    scene.input = r.path(scene.input);
    if (std::string why = controllers::check_exists(scene.input); !why.empty())
      return r.at(input_node.source(), name + ".input: " + why);
  }
  if (!scene.shards.empty()) {
    scene.shards = r.path(scene.shards);
    if (std::string why = controllers::check_exists(scene.shards); !why.empty())
      return r.at(table.get("shards")->source(), name + ".shards: " + why);
  }
  if (const toml::node* set = table.get("set")) {
    const toml::array* list = set->as_array();
    if (!list) return r.at(set->source(), name + ".set: expected a list of \"NAME=VALUE\"");
    for (const toml::node& item : *list) {
      if (!item.is_string()) return r.at(item.source(), name + ".set: expected \"NAME=VALUE\"");
      const std::string assignment = item.as_string()->get();
      // No parameter's NAME=VALUE is this long: said here, quoted short.
      if (assignment.size() > 2 * controllers::kQuotedValueLimit)
        return r.at(item.source(), name + ".set: \"" + live::shortened(assignment) + "\" is no NAME=VALUE");
      if (std::string e = all.params.set_text(assignment); !e.empty()) return r.at(item.source(), name + ".set: " + e);
      scene.sets.push_back(assignment);
    }
  }
  if (!scene.preset.empty()) {
    controllers::PresetLibrary presets;
    presets.open(controllers::preset_search(presets_folder), scene.style, all.params);
    if (!presets.find(scene.preset)) {
      const toml::source_region& where = table.get("preset")->source();
      if (std::string why = presets.problem(scene.preset); !why.empty()) return r.at(where, name + ".preset: " + why);
      return r.at(where, name + ".preset: no preset \"" + live::shortened(scene.preset) + "\" of " + scene.style +
                             " in " + live::shortened(presets.folder().string(), controllers::kQuotedPathLimit));
    }
  }
  return {};
}

}  // namespace config

std::string parse_install_config(std::string_view text, std::string_view name, const std::filesystem::path& folder,
                                 InstallConfig& out) {
  toml::table root;
  if (std::string error = config::parse_file(text, name, root); !error.empty()) return error;
  const Reader r(name, folder);
  InstallConfig config;
  if (std::string e = r.known_keys(root, "the file", {"output", "playlist", "schedule", "log", "watch", "controls", "scene"});
      !e.empty())
    return e;
  auto table_of = [&](std::string_view key, const toml::table*& table) -> std::string {
    table = nullptr;
    if (const toml::node* node = root.get(key)) {
      table = node->as_table();
      if (!table) {
        std::string what = "[";  // (built up, not by operator+: GCC 12 warns of a restrict overlap there)
        what.append(key).append("] must be a table");
        return r.at(node->source(), what);
      }
    }
    return {};
  };
  const toml::table* table = nullptr;
  if (std::string e = table_of("output", table); !e.empty()) return e;
  if (table) {
    if (std::string e = r.known_keys(*table, "output", {"fullscreen", "monitor", "size", "fit", "fps", "heartbeat", "v4l2_out", "record",
                                                     "stream", "mapping"});
        !e.empty())
      return e;
    std::string size;
    if (std::string e = r.boolean(*table, "output", "fullscreen", config.fullscreen); !e.empty()) return e;
    if (std::string e = r.text(*table, "output", "monitor", config.monitor); !e.empty()) return e;
    if (std::string e = r.text(*table, "output", "size", size); !e.empty()) return e;
    if (!size.empty() && !parse_size(size, config.width, config.height))
      return r.at(table->get("size")->source(), "output.size: \"" + live::shortened(size) + "\" is not WxH (16..8192)");
    if (std::string e = r.text(*table, "output", "fit", config.fit); !e.empty()) return e;
    if (!render::fit_named(config.fit))
      return r.at(table->get("fit")->source(), "output.fit: \"" + live::shortened(config.fit) + "\" is not " +
                                                   std::string(render::kFitNames));
    if (std::string e = r.number(*table, "output", "fps", kFps, config.fps); !e.empty()) return e;
    if (std::string e = r.text(*table, "output", "heartbeat", config.heartbeat); !e.empty()) return e;
    config.heartbeat = r.path(config.heartbeat);
    if (std::string e = r.text(*table, "output", "v4l2_out", config.v4l2_out); !e.empty()) return e;
    if (std::string e = r.text(*table, "output", "record", config.record); !e.empty()) return e;
    config.record = r.path(config.record);
    if (std::string e = r.text(*table, "output", "stream", config.stream); !e.empty()) return e;
    if (std::string why = config.stream.empty() ? "" : render::check_stream_url(config.stream); !why.empty()) {
      constexpr std::string_view kOption = "--stream-out ";  // the option's name, said here as the key's
      if (std::string_view(why).substr(0, kOption.size()) == kOption) why.erase(0, kOption.size());
      return r.at(table->get("stream")->source(), "output.stream: " + why);
    }
    if (std::string e = r.text(*table, "output", "mapping", config.mapping); !e.empty()) return e;
    config.mapping = r.path(config.mapping);
    // Read now, so `install --check` says what is wrong in it (its own FILE:LINE:COLUMN).
    if (render::Mapping mapping; !config.mapping.empty())
      if (std::string why = render::read_mapping(config.mapping, mapping); !why.empty())
        return r.at(table->get("mapping")->source(), "output.mapping: " + why);
  }
  if (std::string e = table_of("playlist", table); !e.empty()) return e;
  if (table) {
    if (std::string e = r.known_keys(*table, "playlist", {"loop", "crossfade", "presets", "lookahead", "past", "seed"});
        !e.empty())
      return e;
    std::int64_t lookahead = config.lookahead, past = config.past, seed = 1;
    if (std::string e = r.boolean(*table, "playlist", "loop", config.loop); !e.empty()) return e;
    if (std::string e = r.number(*table, "playlist", "crossfade", kCrossfade, config.crossfade); !e.empty()) return e;
    if (std::string e = r.text(*table, "playlist", "presets", config.presets_folder); !e.empty()) return e;
    if (std::string e = r.whole(*table, "playlist", "lookahead", 0, 600, lookahead); !e.empty()) return e;
    if (std::string e = r.whole(*table, "playlist", "past", 0, 3000, past); !e.empty()) return e;
    if (std::string e = r.whole(*table, "playlist", "seed", 0, INT64_MAX, seed); !e.empty()) return e;
    config.presets_folder = r.path(config.presets_folder);
    config.lookahead = static_cast<int>(lookahead);
    config.past = static_cast<int>(past);
    config.seed = static_cast<std::uint64_t>(seed);
  }
  if (std::string e = table_of("log", table); !e.empty()) return e;
  if (table) {
    if (std::string e = r.known_keys(*table, "log", {"file", "max_kb", "keep"}); !e.empty()) return e;
    std::int64_t max_kb = static_cast<std::int64_t>(config.log_max_bytes / 1024), keep = config.log_keep;
    if (std::string e = r.text(*table, "log", "file", config.log_file); !e.empty()) return e;
    if (std::string e = r.whole(*table, "log", "max_kb", 1, 1 << 20, max_kb); !e.empty()) return e;
    if (std::string e = r.whole(*table, "log", "keep", 1, 100, keep); !e.empty()) return e;
    config.log_file = r.path(config.log_file);
    config.log_max_bytes = static_cast<std::uint64_t>(max_kb) * 1024;
    config.log_keep = static_cast<int>(keep);
  }
  if (std::string e = table_of("controls", table); !e.empty()) return e;
  if (table) {
    if (std::string e = r.known_keys(*table, "controls", {"peers"}); !e.empty()) return e;
    if (const toml::node* peers = table->get("peers")) {
      const toml::array* list = peers->as_array();
      if (!list) return r.at(peers->source(), "controls.peers: expected a list of \"HOST:PORT\"");
      for (const toml::node& item : *list) {
        if (!item.is_string()) return r.at(item.source(), "controls.peers: expected \"HOST:PORT\"");
        const std::string peer = item.as_string()->get();
        std::string host;
        int port = 0;
        if (std::string e = controllers::parse_osc_target(peer, host, port, "controls.peers"); !e.empty())
          return r.at(item.source(), e);
        config.peers.push_back(peer);
      }
    }
  }
  if (std::string e = table_of("watch", table); !e.empty()) return e;
  if (table) {
    if (std::string e = r.known_keys(*table, "watch", {"absent_seconds", "stuck_seconds", "black_seconds", "silent_seconds"});
        !e.empty())
      return e;
    for (auto [key, out] : {std::pair{"absent_seconds", &config.absent_seconds}, {"stuck_seconds", &config.stuck_seconds},
                            {"black_seconds", &config.black_seconds}, {"silent_seconds", &config.silent_seconds}})
      if (std::string e = r.number(*table, "watch", key, kWatch, *out); !e.empty()) return e;
  }
  if (const toml::node* node = root.get("schedule")) {
    const toml::array* windows = node->as_array();
    if (!windows || !windows->is_array_of_tables())
      return r.at(node->source(), "schedule: expected [[schedule]] tables (from = \"HH:MM\", to = \"HH:MM\")");
    for (const toml::node& item : *windows) {
      const toml::table& window = *item.as_table();
      if (std::string e = r.known_keys(window, "schedule", {"from", "to", "days"}); !e.empty()) return e;
      TimeWindow w;
      for (auto [key, out] : {std::pair{"from", &w.from_minute}, {"to", &w.to_minute}}) {
        const toml::node* clock = window.get(key);
        if (!clock) return r.at(window.source(), std::string("schedule: no ") + key + " (" + key + " = \"HH:MM\")");
        *out = clock->is_string() ? parse_clock(clock->as_string()->get()) : -1;
        const bool from = std::string_view(key) == "from";
        if (*out < 0 || (from && *out == 24 * 60))
          return r.at(clock->source(), std::string("schedule.") + key + ": expected \"HH:MM\" (00:00 .. " +
                                           (from ? "23:59" : "24:00") + ")");
      }
      if (const toml::node* days = window.get("days")) {
        const toml::array* list = days->as_array();
        if (!list) return r.at(days->source(), "schedule.days: expected a list such as [\"mon\", \"tue\"]");
        w.days = 0;
        for (const toml::node& day : *list) {
          const auto found = day.is_string() ? std::find(kDays.begin(), kDays.end(), day.as_string()->get()) : kDays.end();
          if (found == kDays.end()) return r.at(day.source(), "schedule.days: expected mon, tue, wed, thu, fri, sat or sun");
          w.days |= static_cast<std::uint8_t>(1u << (found - kDays.begin()));
        }
        if (w.days == 0) return r.at(days->source(), "schedule.days: no days (leave it out for every day)");
      }
      config.schedule.push_back(w);
    }
  }
  const toml::node* scenes = root.get("scene");
  if (!scenes) return controllers::error_at(name, 1, 1, "no scenes ([[scene]] with input, style, duration)");
  const toml::array* list = scenes->as_array();
  if (!list || !list->is_array_of_tables() || list->empty())
    return r.at(scenes->source(), "scene: expected [[scene]] tables");
  live::AllParams all;  // every parameter a scene's `set` may name, once
  const std::filesystem::path presets(config.presets_folder);  // empty: the user's, then the shipped (read_scene)
  for (const toml::node& item : *list) {
    SceneConfig scene;
    if (std::string e = config::read_scene(r, *item.as_table(), config.scenes.size() + 1, all, presets, true, {}, scene); !e.empty()) return e;
    config.scenes.push_back(std::move(scene));
  }
  out = std::move(config);
  return {};
}

std::string load_install_config(const std::filesystem::path& path, InstallConfig& out) {
  std::string text;
  if (std::string error = controllers::read_text_file(path, text); !error.empty()) return error;
  return parse_install_config(text, path.string(), path.parent_path(), out);
}

std::string check_install_numbers(const InstallConfig& config) {
  std::string e = outside("output.fps", config.fps, kFps);
  if (e.empty() && !render::fit_named(config.fit))
    e = "output.fit: \"" + live::shortened(config.fit) + "\" is not " + std::string(render::kFitNames);
  if (e.empty()) e = outside("playlist.crossfade", config.crossfade, kCrossfade);
  for (auto [key, value] : {std::pair{"watch.absent_seconds", config.absent_seconds},
                            {"watch.stuck_seconds", config.stuck_seconds}, {"watch.black_seconds", config.black_seconds},
                            {"watch.silent_seconds", config.silent_seconds}})
    if (e.empty()) e = outside(key, value, kWatch);
  for (std::size_t i = 0; i < config.scenes.size() && e.empty(); ++i) {
    const std::string scene = "scene " + std::to_string(i + 1);
    e = outside(scene + ".duration", config.scenes[i].duration, kDuration);
    if (e.empty()) e = outside(scene + ".camera_fps", config.scenes[i].camera_fps, kCameraFps);
  }
  return e;
}

bool schedule_open(const std::vector<TimeWindow>& schedule, const std::tm& now) {
  if (schedule.empty()) return true;
  const int minute = now.tm_hour * 60 + now.tm_min;
  const int today = (now.tm_wday + 6) % 7;  // tm_wday 0 is Sunday; the windows count from Monday
  const int yesterday = (today + 6) % 7;
  for (const TimeWindow& w : schedule) {
    if (w.from_minute < w.to_minute) {
      if ((w.days >> today & 1) && minute >= w.from_minute && minute < w.to_minute) return true;
    } else {  // past midnight: opened today and running on, or opened yesterday and still running
      if ((w.days >> today & 1) && minute >= w.from_minute) return true;
      if ((w.days >> yesterday & 1) && minute < w.to_minute) return true;
    }
  }
  return false;
}

int minutes_to_schedule_change(const std::vector<TimeWindow>& schedule, const std::tm& now) {
  if (schedule.empty()) return -1;
  const bool open_now = schedule_open(schedule, now);
  const int start = now.tm_hour * 60 + now.tm_min;
  constexpr int kLookAhead = 8 * 24 * 60;  // a week covers every window's days; a day more its run past midnight
  for (int m = 1; m <= kLookAhead; ++m) {
    const int minute = start + m;
    std::tm then{};
    then.tm_wday = (now.tm_wday + minute / (24 * 60)) % 7;
    then.tm_hour = minute % (24 * 60) / 60;
    then.tm_min = minute % 60;
    if (schedule_open(schedule, then) != open_now) return m;
  }
  return -1;
}

std::string local_time_after(const std::tm& now, int minutes) {
  using namespace std::chrono;
  const int minute = now.tm_hour * 60 + now.tm_min + std::max(0, minutes);
  const sys_days day = sys_days(year_month_day(year(now.tm_year + 1900), month(static_cast<unsigned>(now.tm_mon + 1)),
                                               std::chrono::day(static_cast<unsigned>(now.tm_mday)))) +
                       days(minute / (24 * 60));
  const year_month_day date(day);
  char text[32];
  std::snprintf(text, sizeof text, "%04d-%02u-%02u %02d:%02d", static_cast<int>(date.year()),
                static_cast<unsigned>(date.month()), static_cast<unsigned>(date.day()), minute % (24 * 60) / 60,
                minute % 60);
  return text;
}

std::string describe_schedule(const std::vector<TimeWindow>& schedule, const std::tm& now) {
  const bool open_now = schedule_open(schedule, now);
  const int change = minutes_to_schedule_change(schedule, now);
  if (change < 0) return open_now ? "open, never closing" : "closed, never opening";
  return (open_now ? "open until " : "closed until ") + local_time_after(now, change);
}

}  // namespace cubism::app
