// Shard sets: interpolation and the JSON file.
#include "live/shard_set.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <glm/common.hpp>
#include <nlohmann/json.hpp>

#include "live/echo.hpp"
#include "live/output_file.hpp"

namespace cubism::live {
namespace {

// The keyframes either side of t and the weight of the later one.
template <typename Key>
std::pair<const Key*, const Key*> around(const std::vector<Key>& keys, double t, double& w) {
  w = 0.0;
  if (keys.empty()) return {nullptr, nullptr};
  if (t <= keys.front().t) return {&keys.front(), &keys.front()};
  if (t >= keys.back().t) return {&keys.back(), &keys.back()};
  const auto later = std::upper_bound(keys.begin(), keys.end(), t, [](double v, const Key& k) { return v < k.t; });
  const Key& b = *later;
  const Key& a = *(later - 1);
  w = b.t > a.t ? (t - a.t) / (b.t - a.t) : 0.0;
  return {&a, &b};
}

glm::dvec2 point(const nlohmann::json& j, const std::string& where) {
  if (!j.is_array() || j.size() != 2 || !j[0].is_number() || !j[1].is_number())
    throw std::runtime_error(where + ": expected [x, y]");
  return {j[0].get<double>(), j[1].get<double>()};
}

double number(const nlohmann::json& j, const char* key, const std::string& where, double fallback, bool required) {
  if (!j.contains(key)) {
    if (required) throw std::runtime_error(where + ": \"" + key + "\" is missing");
    return fallback;
  }
  if (!j[key].is_number()) throw std::runtime_error(where + ": \"" + key + "\" must be a number");
  return j[key].get<double>();
}

template <typename Key>
void sort_keys(std::vector<Key>& keys, const std::string& where) {
  std::stable_sort(keys.begin(), keys.end(), [](const Key& x, const Key& y) { return x.t < y.t; });
  for (std::size_t i = 1; i < keys.size(); ++i)
    if (keys[i].t == keys[i - 1].t) throw std::runtime_error(where + ": two keyframes at t " + std::to_string(keys[i].t));
}

}  // namespace

LineKey SweptLine::at(double t) const {
  double w = 0.0;
  const auto [a, b] = around(keys, t, w);
  if (!a) return {};
  return {t, a->a + (b->a - a->a) * w, a->b + (b->b - a->b) * w};
}

EllipseKey SweptEllipse::at(double t) const {
  double w = 0.0;
  const auto [a, b] = around(keys, t, w);
  if (!a) return {};
  return {t, a->centre + (b->centre - a->centre) * w, a->axes + (b->axes - a->axes) * w, a->angle + (b->angle - a->angle) * w};
}

namespace {
template <typename Key>
void set_key_in(std::vector<Key>& keys, const Key& key) {
  const auto at = std::lower_bound(keys.begin(), keys.end(), key.t - kSameKeyTime,
                                   [](const Key& k, double t) { return k.t < t; });
  if (at != keys.end() && std::abs(at->t - key.t) <= kSameKeyTime) *at = key;
  else keys.insert(at, key);
}
template <typename Key>
bool remove_key_in(std::vector<Key>& keys, double t) {
  if (keys.size() <= 1) return false;
  const auto at = std::find_if(keys.begin(), keys.end(), [&](const Key& k) { return std::abs(k.t - t) <= kSameKeyTime; });
  if (at == keys.end()) return false;
  keys.erase(at);
  return true;
}
}  // namespace

void SweptLine::set_key(const LineKey& key) { set_key_in(keys, key); }
bool SweptLine::remove_key(double t) { return remove_key_in(keys, t); }
void SweptEllipse::set_key(const EllipseKey& key) { set_key_in(keys, key); }
bool SweptEllipse::remove_key(double t) { return remove_key_in(keys, t); }

int ShardSet::add_line(double t, glm::dvec2 a, glm::dvec2 b) {
  if (lines.size() >= 64 || a == b) return -1;
  lines.push_back({{{t, a, b}}});
  return static_cast<int>(lines.size()) - 1;
}

int ShardSet::add_ellipse(double t, glm::dvec2 centre, glm::dvec2 axes, double angle) {
  ellipses.push_back({{{t, centre, glm::max(axes, glm::dvec2(1e-4)), angle}}});
  return static_cast<int>(ellipses.size()) - 1;
}

void ShardSet::remove_line(std::size_t index) {
  if (index >= lines.size()) return;
  lines.erase(lines.begin() + static_cast<std::ptrdiff_t>(index));
  if (focus == static_cast<int>(index)) focus = 0;
  else if (focus > static_cast<int>(index)) --focus;
}

void ShardSet::remove_ellipse(std::size_t index) {
  if (index < ellipses.size()) ellipses.erase(ellipses.begin() + static_cast<std::ptrdiff_t>(index));
}

double ShardSet::local_time(double frames, double fps, double beats) const {
  double t = unit == Unit::seconds ? frames / std::max(fps, 1e-6) : unit == Unit::beats ? beats : frames;
  if (period > 0.0) t = std::fmod(std::fmod(t, period) + period, period);
  return t;
}

std::string ShardSet::parse(const std::string& text, ShardSet& out) {
  ShardSet set;
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    if (!j.is_object()) return "a shard set is a JSON object";
    for (const auto& [key, value] : j.items())
      if (key != "time_unit" && key != "period" && key != "lines" && key != "ellipses" && key != "focus")
        return "unknown key " + live::quoted(key) + " (known: time_unit, period, lines, ellipses, focus)";
    const std::string unit = j.value("time_unit", std::string("frames"));
    if (unit == "frames") set.unit = Unit::frames;
    else if (unit == "seconds") set.unit = Unit::seconds;
    else if (unit == "beats") set.unit = Unit::beats;
    else return "time_unit " + live::quoted(unit) + ": expected frames, seconds or beats";
    set.period = number(j, "period", "the set", 0.0, false);
    if (set.period < 0.0) return "period must be 0 (no loop) or more";
    if (j.contains("lines")) {
      if (!j["lines"].is_array()) return "\"lines\" must be an array";
      for (std::size_t i = 0; i < j["lines"].size(); ++i) {
        const auto& line = j["lines"][i];
        const std::string where = "lines[" + std::to_string(i) + "]";
        if (!line.contains("keys") || !line["keys"].is_array() || line["keys"].empty())
          return where + ": \"keys\" must be a non-empty array";
        SweptLine swept;
        for (std::size_t k = 0; k < line["keys"].size(); ++k) {
          const auto& key = line["keys"][k];
          const std::string at = where + ".keys[" + std::to_string(k) + "]";
          LineKey lk{number(key, "t", at, 0.0, true), point(key.value("a", nlohmann::json()), at + ".a"),
                     point(key.value("b", nlohmann::json()), at + ".b")};
          if (lk.a == lk.b) return at + ": a and b are the same point";
          swept.keys.push_back(lk);
        }
        sort_keys(swept.keys, where);
        set.lines.push_back(std::move(swept));
      }
    }
    if (j.contains("ellipses")) {
      if (!j["ellipses"].is_array()) return "\"ellipses\" must be an array";
      for (std::size_t i = 0; i < j["ellipses"].size(); ++i) {
        const auto& ellipse = j["ellipses"][i];
        const std::string where = "ellipses[" + std::to_string(i) + "]";
        if (!ellipse.contains("keys") || !ellipse["keys"].is_array() || ellipse["keys"].empty())
          return where + ": \"keys\" must be a non-empty array";
        SweptEllipse swept;
        for (std::size_t k = 0; k < ellipse["keys"].size(); ++k) {
          const auto& key = ellipse["keys"][k];
          const std::string at = where + ".keys[" + std::to_string(k) + "]";
          EllipseKey ek{number(key, "t", at, 0.0, true), point(key.value("centre", nlohmann::json()), at + ".centre"),
                        point(key.value("axes", nlohmann::json()), at + ".axes"), number(key, "angle", at, 0.0, false)};
          if (ek.axes.x <= 0.0 || ek.axes.y <= 0.0) return at + ": axes must be above 0";
          swept.keys.push_back(ek);
        }
        sort_keys(swept.keys, where);
        set.ellipses.push_back(std::move(swept));
      }
    }
    if (set.lines.size() > 64) return std::to_string(set.lines.size()) + " lines: at most 64";
    // A line's index: checked as a number before it becomes one (a huge or
    // fractional value is no line, and casting it would be undefined).
    const double focus = number(j, "focus", "the set", 0.0, false);
    const double lines = static_cast<double>(set.lines.size());
    if (!(focus == 0.0 || (focus >= 0.0 && focus < lines && focus == std::floor(focus)))) {
      char shown[32];
      std::snprintf(shown, sizeof shown, "%g", focus);
      return std::string("focus ") + shown + ": no such line";
    }
    set.focus = static_cast<int>(focus);
  } catch (const nlohmann::json::parse_error& e) {
    return std::string("not JSON: ") + e.what();
  } catch (const std::exception& e) {
    return e.what();
  }
  out = std::move(set);
  return {};
}

std::string ShardSet::load(const std::filesystem::path& file, ShardSet& out) {
  std::ifstream in(file);
  if (!in) return "cannot read shard set " + file.string();
  std::stringstream text;
  text << in.rdbuf();
  const std::string error = parse(text.str(), out);
  return error.empty() ? error : file.string() + ": " + error;
}

std::string ShardSet::to_json() const {
  nlohmann::json j;
  j["time_unit"] = unit == Unit::seconds ? "seconds" : unit == Unit::beats ? "beats" : "frames";
  j["period"] = period;
  j["focus"] = focus;
  j["lines"] = nlohmann::json::array();
  for (const SweptLine& line : lines) {
    nlohmann::json keys = nlohmann::json::array();
    for (const LineKey& k : line.keys) keys.push_back({{"t", k.t}, {"a", {k.a.x, k.a.y}}, {"b", {k.b.x, k.b.y}}});
    j["lines"].push_back({{"keys", keys}});
  }
  j["ellipses"] = nlohmann::json::array();
  for (const SweptEllipse& ellipse : ellipses) {
    nlohmann::json keys = nlohmann::json::array();
    for (const EllipseKey& k : ellipse.keys)
      keys.push_back({{"t", k.t}, {"centre", {k.centre.x, k.centre.y}}, {"axes", {k.axes.x, k.axes.y}}, {"angle", k.angle}});
    j["ellipses"].push_back({{"keys", keys}});
  }
  return j.dump(2) + "\n";
}

std::string ShardSet::save(const std::filesystem::path& file) const { return write_output_file(file, to_json()); }

ShardSet ShardSet::example() {
  // Seven lines in general position (no two parallel inside the frame, no
  // three through one point) cut the frame into about twenty shards, finer
  // about the middle where a subject usually is; each drifts to a second
  // position and back over 20 seconds at 25 fps, so the set loops without a
  // jump on input of any length. An ellipse lies over the upper middle.
  ShardSet set;
  set.period = 500.0;
  auto line = [&](glm::dvec2 a0, glm::dvec2 b0, glm::dvec2 a1, glm::dvec2 b1) {
    set.lines.push_back({{{0.0, a0, b0}, {250.0, a1, b1}, {500.0, a0, b0}}});
  };
  line({0.30, 0.0}, {0.42, 1.0}, {0.36, 0.0}, {0.33, 1.0});   // the left upright
  line({0.64, 0.0}, {0.72, 1.0}, {0.70, 0.0}, {0.61, 1.0});   // the right upright
  line({0.0, 0.30}, {1.0, 0.44}, {0.0, 0.40}, {1.0, 0.28});   // the upper level
  line({0.0, 0.76}, {1.0, 0.64}, {0.0, 0.66}, {1.0, 0.78});   // the lower level
  line({0.0, 0.06}, {0.86, 1.0}, {0.08, 0.0}, {0.92, 1.0});   // the falling diagonal
  line({1.0, 0.08}, {0.14, 1.0}, {0.94, 0.0}, {0.10, 1.0});   // the rising diagonal
  line({0.48, 0.0}, {1.0, 0.58}, {0.56, 0.0}, {1.0, 0.50});   // a cut across the upper right corner
  set.ellipses.push_back({{{0.0, {0.50, 0.42}, {0.10, 0.14}, 10.0},
                           {250.0, {0.54, 0.46}, {0.12, 0.11}, 60.0},
                           {500.0, {0.50, 0.42}, {0.10, 0.14}, 10.0}}});
  set.focus = 4;  // the falling diagonal: shards.*_by_distance measure from it
  return set;
}

}  // namespace cubism::live
