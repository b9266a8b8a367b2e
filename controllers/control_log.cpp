#include "controllers/control_log.hpp"

#include <cmath>
#include <fstream>

#include <nlohmann/json.hpp>

namespace cubism::controllers {

namespace {

void append_number(std::string& out, double value) {
  char text[32];
  // Integers print as such ("12"), the rest with enough digits to read back exactly.
  if (std::isfinite(value) && value == std::floor(value) && std::abs(value) < 1e15)
    std::snprintf(text, sizeof text, "%.1f", value);
  else
    std::snprintf(text, sizeof text, "%.17g", value);
  out += text;
}

void append_integer(std::string& out, std::int64_t value) {
  char text[24];
  std::snprintf(text, sizeof text, "%lld", static_cast<long long>(value));
  out += text;
}

void append_string(std::string& out, std::string_view text) {
  out += '"';
  for (const char c : text) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char escaped[8];
          std::snprintf(escaped, sizeof escaped, "\\u%04x", c);
          out += escaped;
        } else {
          out += c;
        }
    }
  }
  out += '"';
}

void begin(std::string& line, double t, std::string_view source) {
  line.clear();
  line += "{\"t\": ";
  append_number(line, t);
  line += ", \"source\": ";
  append_string(line, source);
}

}  // namespace

ControlLogWriter::~ControlLogWriter() { close(); }

std::string ControlLogWriter::open(const std::filesystem::path& path) {
  close();
  file_ = std::fopen(path.c_str(), "w");
  if (!file_) return path.string() + ": cannot be written";
  line_.reserve(4096);
  lines_ = 0;
  return "";
}

void ControlLogWriter::close() {
  if (file_) std::fclose(file_);
  file_ = nullptr;
}

void ControlLogWriter::flush() {
  if (file_) std::fflush(file_);
}

std::int64_t ControlLogWriter::finish_line() {
  line_ += "}\n";
  std::fwrite(line_.data(), 1, line_.size(), file_);
  return ++lines_;
}

std::int64_t ControlLogWriter::device(double t, const DeviceEvent& event) {
  if (!file_) return -1;
  begin(line_, t, to_string(event.kind));
  switch (event.kind) {
    case DeviceKind::midi:
    case DeviceKind::hid:
      line_ += event.kind == DeviceKind::midi ? ", \"port\": " : ", \"device\": ";
      append_string(line_, event.device.view());
      line_ += event.kind == DeviceKind::midi ? ", \"bytes\": [" : ", \"report\": [";
      for (std::size_t i = 0; i < event.byte_count; ++i) {
        if (i) line_ += ", ";
        append_integer(line_, event.bytes[i]);
      }
      line_ += ']';
      break;
    case DeviceKind::osc:
      line_ += ", \"address\": ";
      append_string(line_, event.address.view());
      line_ += ", \"args\": [";
      for (std::size_t i = 0; i < event.argument_count; ++i) {
        if (i) line_ += ", ";
        const OscArgument& a = event.arguments[i];
        if (a.type == 's') append_string(line_, a.text.view());
        else if (a.type == 'T' || a.type == 'F') line_ += a.type == 'T' ? "true" : "false";
        else append_number(line_, a.number);
      }
      line_ += ']';
      break;
  }
  return finish_line();
}

std::int64_t ControlLogWriter::param(double t, const live::ParamSpec& spec, double value, std::int64_t cause) {
  if (!file_) return -1;
  begin(line_, t, "param");
  line_ += ", \"name\": ";
  append_string(line_, spec.name);
  line_ += ", \"value\": ";
  append_number(line_, value);
  if (cause >= 0) {
    line_ += ", \"cause\": ";
    append_integer(line_, cause);
  }
  return finish_line();
}

std::int64_t ControlLogWriter::action(double t, const Action& action) {
  if (!file_) return -1;
  begin(line_, t, "action");
  line_ += ", \"action\": ";
  append_string(line_, to_string(action.kind));
  if (action.value >= 0) {
    line_ += ", \"value\": ";
    append_number(line_, action.value);
  }
  if (!action.target.empty()) {
    line_ += ", \"target\": ";
    append_string(line_, action.target.view());
  }
  if (action.cause >= 0) {
    line_ += ", \"cause\": ";
    append_integer(line_, action.cause);
  }
  return finish_line();
}

std::int64_t ControlLogWriter::bindings(double t, std::string_view event, std::string_view file) {
  if (!file_) return -1;
  begin(line_, t, "bindings");
  line_ += ", \"event\": ";
  append_string(line_, event);
  line_ += ", \"file\": ";
  append_string(line_, file);
  return finish_line();
}

std::int64_t ControlLogWriter::frame(double t) {
  if (!file_) return -1;
  begin(line_, t, "frame");
  return finish_line();
}

std::int64_t ControlLogWriter::quality(double t, std::int64_t frame, int level) {
  if (!file_) return -1;
  begin(line_, t, "quality");
  line_ += ", \"frame\": ";
  append_integer(line_, frame);
  line_ += ", \"level\": ";
  append_integer(line_, level);
  return finish_line();
}

std::int64_t ControlLogWriter::recording_gap(double t, std::int64_t frame) {
  if (!file_) return -1;
  begin(line_, t, "recording");
  line_ += ", \"missing\": ";
  append_integer(line_, frame);
  return finish_line();
}

std::string read_control_log(const std::filesystem::path& path, const live::ParamSet& params,
                             std::vector<LoggedEvent>& out) {
  out.clear();
  std::ifstream file(path);
  if (!file) return path.string() + ": cannot be read";
  std::vector<LoggedEvent> events;
  std::string text;
  std::int64_t line = 0;
  double previous_t = -INFINITY;
  auto fail = [&](const std::string& what) { return path.string() + ":" + std::to_string(line) + ": " + what; };
  while (std::getline(file, text)) {
    ++line;
    if (text.find_first_not_of(" \t\r") == std::string::npos) continue;
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error& e) {
      return fail("not JSON (" + std::string(e.what()).substr(std::string(e.what()).find(']') + 2) + ")");
    }
    if (!j.is_object()) return fail("expected a JSON object");
    if (!j.contains("t") || !j["t"].is_number()) return fail("missing \"t\" (a number)");
    if (!j.contains("source") || !j["source"].is_string()) return fail("missing \"source\"");
    LoggedEvent e;
    e.line = line;
    e.t = j["t"].get<double>();
    if (!std::isfinite(e.t)) return fail("\"t\" must be finite");
    if (e.t < previous_t) return fail("\"t\" goes back in time (events must be in order)");
    previous_t = e.t;
    const std::string source = j["source"].get<std::string>();
    auto bytes = [&](const char* key, DeviceEvent& d) -> std::string {
      if (!j.contains(key) || !j[key].is_array()) return std::string("missing \"") + key + "\" (an array of bytes)";
      if (j[key].size() > DeviceEvent::kMaxBytes) return std::string("\"") + key + "\" is too long";
      for (const auto& b : j[key]) {
        if (!b.is_number_integer() || b.get<int>() < 0 || b.get<int>() > 255)
          return std::string("\"") + key + "\" must hold integers 0 .. 255";
        d.bytes[d.byte_count++] = static_cast<std::uint8_t>(b.get<int>());
      }
      return "";
    };
    if (source == "param") {
      e.kind = LoggedKind::param;
      if (!j.contains("name") || !j["name"].is_string()) return fail("missing \"name\"");
      const std::string name = j["name"].get<std::string>();
      const auto id = params.find(name);
      if (!id) return fail("unknown parameter " + name);
      e.param = *id;
      const auto& v = j.contains("value") ? j["value"] : nlohmann::json();
      if (v.is_number()) {
        e.value = v.get<double>();
      } else if (v.is_boolean()) {
        e.value = v.get<bool>() ? 1.0 : 0.0;
      } else if (v.is_string()) {
        const auto& choices = params.spec(*id).choices;
        const auto it = std::find(choices.begin(), choices.end(), v.get<std::string>());
        if (it == choices.end()) return fail(name + ": unknown choice " + v.get<std::string>());
        e.value = static_cast<double>(it - choices.begin());
      } else {
        return fail("missing \"value\"");
      }
      const auto& spec = params.spec(*id);
      if (e.value < spec.min || e.value > spec.max) return fail(name + ": value out of range");
      if (j.contains("cause")) {
        if (!j["cause"].is_number_integer()) return fail("\"cause\" must be a line number");
        e.cause = j["cause"].get<std::int64_t>();
        if (e.cause < 1 || e.cause >= line) return fail("\"cause\" must name an earlier line");
        for (LoggedEvent& earlier : events)
          if (earlier.line == e.cause) earlier.has_recorded_effects = true;
      }
    } else if (source == "midi" || source == "hid") {
      e.kind = LoggedKind::device;
      e.device.kind = source == "midi" ? DeviceKind::midi : DeviceKind::hid;
      const char* name_key = source == "midi" ? "port" : "device";
      if (j.contains(name_key) && j[name_key].is_string()) e.device.device.assign(j[name_key].get<std::string>());
      else if (source == "hid") return fail("missing \"device\"");
      else e.device.device.assign("cubism");
      if (const std::string error = bytes(source == "midi" ? "bytes" : "report", e.device); !error.empty())
        return fail(error);
    } else if (source == "osc") {
      e.kind = LoggedKind::device;
      e.device.kind = DeviceKind::osc;
      if (!j.contains("address") || !j["address"].is_string()) return fail("missing \"address\"");
      e.device.address.assign(j["address"].get<std::string>());
      if (j.contains("args")) {
        if (!j["args"].is_array() || j["args"].size() > DeviceEvent::kMaxArguments)
          return fail("\"args\" must be an array of at most 4 values");
        for (const auto& a : j["args"]) {
          OscArgument& arg = e.device.arguments[e.device.argument_count++];
          if (a.is_number()) arg.type = 'f', arg.number = a.get<double>();
          else if (a.is_string()) arg.type = 's', arg.text.assign(a.get<std::string>());
          else if (a.is_boolean()) arg.type = a.get<bool>() ? 'T' : 'F', arg.number = a.get<bool>() ? 1 : 0;
          else return fail("\"args\" may hold numbers, strings and booleans");
        }
      }
    } else if (source == "action") {
      e.kind = LoggedKind::action;
      const std::string action = j.value("action", "");
      if (action == "freeze") e.action.kind = ActionKind::freeze;
      else if (action == "style") e.action.kind = ActionKind::style;
      else if (action == "preset") e.action.kind = ActionKind::preset;
      else if (action == "tap") e.action.kind = ActionKind::tap;
      else return fail("unknown action \"" + action + "\"");
      if (j.contains("value") && j["value"].is_number()) e.action.value = j["value"].get<double>();
      if (j.contains("target") && j["target"].is_string()) e.action.target.assign(j["target"].get<std::string>());
      if (j.contains("cause") && j["cause"].is_number_integer()) {
        e.action.cause = j["cause"].get<std::int64_t>();
        for (LoggedEvent& earlier : events)
          if (earlier.line == e.action.cause) earlier.has_recorded_effects = true;
      }
    } else if (source == "frame") {
      e.kind = LoggedKind::frame;
    } else if (source == "quality" || source == "recording") {
      // A cube frame index (and a level): integers in range, or the line is refused.
      const char* key = source == "quality" ? "frame" : "missing";
      if (!j.contains(key) || !j[key].is_number_integer() || !(j[key].get<std::int64_t>() >= 0))
        return fail(std::string("missing \"") + key + "\" (a frame number, 0 or more)");
      e.frame = j[key].get<std::int64_t>();
      if (source == "quality") {
        e.kind = LoggedKind::quality;
        constexpr std::int64_t kTopLevel = 3;  // live::kQualityLevels - 1
        if (!j.contains("level") || !j["level"].is_number_integer() ||
            !(j["level"].get<std::int64_t>() >= 0 && j["level"].get<std::int64_t>() <= kTopLevel))
          return fail("missing \"level\" (an integer 0 .. 3)");
        e.level = static_cast<int>(j["level"].get<std::int64_t>());
      } else {
        e.kind = LoggedKind::recording_gap;
      }
    } else if (source == "bindings") {
      e.kind = LoggedKind::bindings;  // a record of what happened; nothing to apply
    } else {
      return fail("unknown source \"" + source + "\" (param, midi, osc, hid, action, bindings, frame, quality, recording)");
    }
    events.push_back(std::move(e));
  }
  out = std::move(events);
  return "";
}

ControlReplay::ControlReplay(std::vector<LoggedEvent> events) : events_(std::move(events)) {
  for (const LoggedEvent& e : events_) {
    if (e.kind == LoggedKind::frame) frame_times_.push_back(e.t);
    if (e.kind == LoggedKind::quality) quality_.push_back({e.frame, e.level});
    if (e.kind == LoggedKind::recording_gap) gaps_.push_back(e.frame);
  }
}

std::size_t ControlReplay::feed_until(double t, std::int64_t now_ns, ControlRouter& router) {
  std::size_t fed = 0;
  while (next_ < events_.size() && events_[next_].t <= t) {
    const LoggedEvent& e = events_[next_++];
    ++fed;
    switch (e.kind) {
      case LoggedKind::param: router.change(e.param, e.value, e.cause); break;
      case LoggedKind::device:
        // Recorded effects are replayed as their own param events; only a device event
        // without any (a hand-written log, or MIDI clock) goes through the bindings.
        if (!e.has_recorded_effects) router.handle(e.device, e.line, now_ns);
        break;
      case LoggedKind::action:
        // An action whose parameter changes were recorded (a preset's crossfade)
        // is replayed through those; the others (freeze, tap, style) run again.
        if (!e.has_recorded_effects) router.act(e.action.kind, e.action.value, e.action.target.view(), e.line);
        break;
      case LoggedKind::bindings:
      case LoggedKind::frame:
      case LoggedKind::quality:        // the engine follows these by frame (render_show)
      case LoggedKind::recording_gap: break;
    }
  }
  return fed;
}

}  // namespace cubism::controllers
