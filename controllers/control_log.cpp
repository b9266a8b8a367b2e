#include "controllers/control_log.hpp"

#include <cmath>
#include <algorithm>
#include <climits>

#include <nlohmann/json.hpp>

#include "controllers/text_file.hpp"
#include "live/echo.hpp"

namespace cubism::controllers {

namespace {

void append_number(std::string& out, double value) {
  char text[32];
  // Integers print as such ("12.0"), the rest with enough digits to read back
  // exactly. Callers never hand a value that is not finite (JSON has no NaN).
  if (value == std::floor(value) && std::abs(value) < 1e15)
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

// The length of the well-formed UTF-8 sequence at the start of `text`
// (RFC 3629: no overlong forms, no surrogates, at most U+10FFFF), or 0.
std::size_t utf8_sequence(std::string_view text) {
  const auto byte = [&](std::size_t i) { return static_cast<unsigned char>(text[i]); };
  const unsigned char lead = byte(0);
  std::size_t length = 0;
  unsigned char low = 0x80, high = 0xbf;  // the range of the second byte
  if (lead < 0x80) return 1;
  if (lead >= 0xc2 && lead <= 0xdf) length = 2;
  else if (lead >= 0xe0 && lead <= 0xef) length = 3, low = lead == 0xe0 ? 0xa0 : 0x80, high = lead == 0xed ? 0x9f : 0xbf;
  else if (lead >= 0xf0 && lead <= 0xf4) length = 4, low = lead == 0xf0 ? 0x90 : 0x80, high = lead == 0xf4 ? 0x8f : 0xbf;
  else return 0;
  if (text.size() < length || byte(1) < low || byte(1) > high) return 0;
  for (std::size_t i = 2; i < length; ++i)
    if ((byte(i) & 0xc0) != 0x80) return 0;
  return length;
}

// A JSON string. Bytes that are not UTF-8 (a device name, an OSC string cut
// mid-character) become U+FFFD, as a JSON reader would only refuse them.
// Written by hand rather than through nlohmann::json's dump, which would
// allocate a value per string in the frame loop.
void append_string(std::string& out, std::string_view text) {
  out += '"';
  for (std::size_t i = 0; i < text.size();) {
    const char c = text[i];
    const std::size_t length = utf8_sequence(text.substr(i));
    if (length == 0) {
      out += "\ufffd";
      ++i;
      continue;
    }
    if (length > 1) {
      out.append(text.data() + i, length);
      i += length;
      continue;
    }
    ++i;
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char escaped[8];
          std::snprintf(escaped, sizeof escaped, "\\u%04x", static_cast<unsigned>(c));
          out += escaped;
        } else {
          out += c;
        }
    }
  }
  out += '"';
}

// ", \"cause\": 7" for a log line, ", \"cause\": \"audio.low\"" for an audio source, nothing for none.
void append_cause(std::string& out, std::int64_t cause) {
  AudioSource source{};
  if (cause >= 0) {
    out += ", \"cause\": ";
    append_integer(out, cause);
  } else if (audio_source_of_cause(cause, source)) {
    out += ", \"cause\": \"audio.";
    out += to_string(source);
    out += '"';
  }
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

bool ControlLogWriter::writable(double t, double value) {
  if (!file_) return false;
  if (std::isfinite(t) && std::isfinite(value)) return true;
  ++dropped_;
  return false;
}

std::int64_t ControlLogWriter::device(double t, const DeviceEvent& event) {
  if (!writable(t)) return -1;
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
        else if (a.type == '?' || !std::isfinite(a.number)) line_ += "null";  // refused live, and so in replay
        else append_number(line_, a.number);
      }
      line_ += ']';
      break;
  }
  if (event.truncated) line_ += ", \"truncated\": true";
  return finish_line();
}

std::int64_t ControlLogWriter::param(double t, const live::ParamSpec& spec, double value, std::int64_t cause) {
  if (!writable(t, value)) return -1;
  begin(line_, t, "param");
  line_ += ", \"name\": ";
  append_string(line_, spec.name);
  line_ += ", \"value\": ";
  append_number(line_, value);
  append_cause(line_, cause);
  return finish_line();
}

std::int64_t ControlLogWriter::action(double t, const Action& action, int input) {
  if (!writable(t, action.value)) return -1;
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
  if (input >= 0) {
    line_ += ", \"input\": ";
    append_integer(line_, input);
  }
  append_cause(line_, action.cause);
  return finish_line();
}

std::int64_t ControlLogWriter::bindings(double t, std::string_view event, std::string_view file) {
  if (!writable(t)) return -1;
  begin(line_, t, "bindings");
  line_ += ", \"event\": ";
  append_string(line_, event);
  line_ += ", \"file\": ";
  append_string(line_, file);
  return finish_line();
}

std::int64_t ControlLogWriter::frame(double t) {
  if (!writable(t)) return -1;
  begin(line_, t, "frame");
  return finish_line();
}

std::int64_t ControlLogWriter::quality(double t, std::int64_t frame, int level) {
  if (!writable(t)) return -1;
  begin(line_, t, "quality");
  line_ += ", \"frame\": ";
  append_integer(line_, frame);
  line_ += ", \"level\": ";
  append_integer(line_, level);
  return finish_line();
}

std::int64_t ControlLogWriter::recording_gap(double t, std::int64_t frame) {
  if (!writable(t)) return -1;
  begin(line_, t, "recording");
  line_ += ", \"missing\": ";
  append_integer(line_, frame);
  return finish_line();
}

std::int64_t ControlLogWriter::transport(double t, const TransportLine& decision) {
  const double sum = decision.speed + decision.loop_in + decision.loop_out + decision.position;  // NaN or inf in any
  if (!writable(t, sum)) return -1;
  begin(line_, t, "transport");
  if (decision.input != 0) {  // input 0's line reads as it did before banks had transports
    line_ += ", \"input\": ";
    append_integer(line_, decision.input);
  }
  line_ += ", \"frame\": ";
  append_integer(line_, decision.frame);
  line_ += decision.playing ? ", \"playing\": true" : ", \"playing\": false";
  line_ += ", \"speed\": ";
  append_number(line_, decision.speed);
  line_ += ", \"loop_in\": ";
  append_number(line_, decision.loop_in);
  line_ += ", \"loop_out\": ";
  append_number(line_, decision.loop_out);
  line_ += ", \"position\": ";
  append_number(line_, decision.position);
  return finish_line();
}

std::int64_t ControlLogWriter::stand_in(double t, std::int64_t input, std::int64_t first, std::int64_t count) {
  if (!writable(t)) return -1;
  begin(line_, t, "stand_in");
  if (input != 0) {
    line_ += ", \"input\": ";
    append_integer(line_, input);
  }
  line_ += ", \"frame\": ";
  append_integer(line_, first);
  line_ += ", \"count\": ";
  append_integer(line_, count);
  return finish_line();
}

std::int64_t ControlLogWriter::tempo(double t, double bpm, double beats, bool audio) {
  if (!writable(t, bpm + beats)) return -1;
  begin(line_, t, "tempo");
  line_ += ", \"bpm\": ";
  append_number(line_, bpm);
  line_ += ", \"beats\": ";
  append_number(line_, beats);
  if (audio) line_ += ", \"clock\": \"audio\"";
  return finish_line();
}

namespace {

using Json = nlohmann::json;

// One line's object read into `e`: "" or what is wrong with it. `events` are
// the lines before it (a "cause" marks the one it names).
std::string read_event(const Json& j, std::int64_t line, const live::ParamSet& params, std::vector<LoggedEvent>& events,
                       LoggedEvent& e) {
  const auto member = [&](const char* key) -> const Json* {
    const auto it = j.find(key);
    return it == j.end() ? nullptr : &*it;
  };
  const auto text = [&](const char* key, std::string_view& out) {
    const Json* v = member(key);
    if (!v || !v->is_string()) return false;
    out = v->get_ref<const std::string&>();
    return true;
  };
  // A line number: JSON reads a non-negative integer as unsigned.
  const auto line_number = [&](const Json& v, std::int64_t& out) {
    if (!v.is_number_unsigned() || v.get<std::uint64_t>() > static_cast<std::uint64_t>(INT64_MAX)) return false;
    out = static_cast<std::int64_t>(v.get<std::uint64_t>());
    return true;
  };
  const auto mark_cause = [&](std::int64_t cause) {
    for (LoggedEvent& earlier : events)
      if (earlier.line == cause) earlier.has_recorded_effects = true;
  };
  const auto read_cause = [&](std::int64_t& out) -> std::string {
    const Json* v = member("cause");
    if (!v) return "";
    if (v->is_string()) {  // an audio source: "audio.low"
      const std::string& name = v->get_ref<const std::string&>();
      AudioSource source{};
      if (name.rfind("audio.", 0) != 0 || !parse_audio_source(std::string_view(name).substr(6), source))
        return "unknown cause \"" + live::shortened(name) +
               "\" (a line number, or audio.level, audio.low, audio.mid, audio.high, audio.onset, audio.beat, audio.bpm)";
      out = audio_cause(source);
      return "";
    }
    if (!line_number(*v, out) || out < 1 || out >= line) return "\"cause\" must name an earlier line";
    mark_cause(out);
    return "";
  };
  const auto bytes = [&](const char* key, DeviceEvent& d) -> std::string {
    const Json* list = member(key);
    if (!list || !list->is_array()) return std::string("missing \"") + key + "\" (an array of bytes)";
    if (list->size() > DeviceEvent::kMaxBytes)
      return std::string("\"") + key + "\" holds more than " + std::to_string(DeviceEvent::kMaxBytes) + " bytes";
    for (const Json& b : *list) {
      if (!b.is_number_unsigned() || b.get<std::uint64_t>() > 255)
        return std::string("\"") + key + "\" must hold integers 0 .. 255";
      d.bytes[d.byte_count++] = static_cast<std::uint8_t>(b.get<std::uint64_t>());
    }
    return "";
  };

  const Json* t = member("t");
  if (!t || !t->is_number()) return "missing \"t\" (a number)";
  std::string_view source;
  if (!text("source", source)) return "missing \"source\" (a string)";
  e.line = line;
  e.t = t->get<double>();
  if (!std::isfinite(e.t)) return "\"t\" must be finite";
  if (const Json* truncated = member("truncated")) {
    if (!truncated->is_boolean()) return "\"truncated\" must be true or false";
    e.device.truncated = truncated->get<bool>();
  }

  if (source == "param") {
    e.kind = LoggedKind::param;
    std::string_view name;
    if (!text("name", name)) return "missing \"name\" (a string)";
    const auto id = params.find(name);
    if (!id) return "unknown parameter " + live::shortened(name);
    e.param = *id;
    const live::ParamSpec& spec = params.spec(*id);
    const Json* v = member("value");
    if (v && v->is_number()) {
      e.value = v->get<double>();
    } else if (v && v->is_boolean()) {
      e.value = v->get<bool>() ? 1.0 : 0.0;
    } else if (v && v->is_string()) {
      const std::string& choice = v->get_ref<const std::string&>();
      const auto it = std::find(spec.choices.begin(), spec.choices.end(), choice);
      if (it == spec.choices.end()) return spec.name + ": unknown choice \"" + live::shortened(choice) + "\"";
      e.value = static_cast<double>(it - spec.choices.begin());
    } else {
      return "missing \"value\" (a number, true/false or a choice's name)";
    }
    if (!(e.value >= spec.min && e.value <= spec.max)) return spec.name + ": value out of range";
    return read_cause(e.cause);
  }
  if (source == "midi" || source == "hid") {
    e.kind = LoggedKind::device;
    e.device.kind = source == "midi" ? DeviceKind::midi : DeviceKind::hid;
    const char* name_key = source == "midi" ? "port" : "device";
    std::string_view name = "cubism";
    if (member(name_key) && !text(name_key, name)) return std::string("\"") + name_key + "\" must be a string";
    if (source == "hid" && !member(name_key)) return "missing \"device\" (a string)";
    if (!e.device.device.assign(name)) e.device.truncated = true;
    return bytes(source == "midi" ? "bytes" : "report", e.device);
  }
  if (source == "osc") {
    e.kind = LoggedKind::device;
    e.device.kind = DeviceKind::osc;
    std::string_view address;
    if (!text("address", address)) return "missing \"address\" (a string)";
    if (!e.device.address.assign(address)) e.device.truncated = true;
    if (const Json* args = member("args")) {
      if (!args->is_array() || args->size() > DeviceEvent::kMaxArguments)
        return "\"args\" must be an array of at most " + std::to_string(DeviceEvent::kMaxArguments) + " values";
      for (const Json& a : *args) {
        OscArgument& arg = e.device.arguments[e.device.argument_count++];
        if (a.is_number()) arg.type = 'f', arg.number = a.get<double>();
        else if (a.is_string()) arg.type = 's', e.device.truncated |= !arg.text.assign(a.get_ref<const std::string&>());
        else if (a.is_boolean()) arg.type = a.get<bool>() ? 'T' : 'F', arg.number = a.get<bool>() ? 1 : 0;
        else if (a.is_null()) arg.type = '?';  // an argument live refused (a blob, a number not finite)
        else return "\"args\" may hold numbers, strings, booleans and null";
      }
    }
    return "";
  }
  if (source == "action") {
    e.kind = LoggedKind::action;
    std::string_view action;
    constexpr const char* kActions = "freeze, style, preset, tap, play, pause, restart, cue_point, jump, input, cue or reseed";
    if (!text("action", action)) return std::string("\"action\" must be one of ") + kActions;
    if (!parse_action(action, e.action.kind) || e.action.kind == ActionKind::none)
      return "unknown action \"" + live::shortened(action) + "\" (" + kActions + ")";
    if (const Json* value = member("value")) {
      if (!value->is_number() || !(value->get<double>() >= 0.0)) return "\"value\" must be a number, 0 or more";
      e.action.value = value->get<double>();
    }
    if (member("target")) {
      std::string_view target;
      if (!text("target", target)) return "\"target\" must be a string";
      if (!e.action.target.assign(target)) return "\"target\" is too long: \"" + live::shortened(target) + "\"";
    }
    if (const Json* input = member("input")) {
      constexpr std::uint64_t kMostInputs = 999;  // a bank's inputs are numbered 0 .. 999, as triggers name them
      if (!input->is_number_unsigned() || input->get<std::uint64_t>() > kMostInputs)
        return "\"input\" must be an input's number, 0 .. 999";
      e.input = static_cast<int>(input->get<std::uint64_t>());
    }
    return read_cause(e.action.cause);
  }
  if (source == "frame") {
    e.kind = LoggedKind::frame;
    return "";
  }
  if (source == "quality" || source == "recording") {
    // A cube frame index (and a level): integers in range, or the line is refused.
    const char* key = source == "quality" ? "frame" : "missing";
    const Json* frame = member(key);
    if (!frame || !line_number(*frame, e.frame)) return std::string("missing \"") + key + "\" (a frame number, 0 or more)";
    if (source == "recording") {
      e.kind = LoggedKind::recording_gap;
      return "";
    }
    e.kind = LoggedKind::quality;
    constexpr std::uint64_t kTopLevel = 3;  // live::kQualityLevels - 1
    const Json* level = member("level");
    if (!level || !level->is_number_unsigned() || level->get<std::uint64_t>() > kTopLevel)
      return "missing \"level\" (an integer 0 .. 3)";
    e.level = static_cast<int>(level->get<std::uint64_t>());
    return "";
  }
  if (source == "transport") {
    e.kind = LoggedKind::transport;
    TransportLine& d = e.transport;
    if (const Json* input = member("input"); input && !line_number(*input, d.input))
      return "\"input\" must be an input's number (0 or more)";
    const Json* frame = member("frame");
    if (!frame || !line_number(*frame, d.frame)) return "missing \"frame\" (a frame number, 0 or more)";
    const Json* playing = member("playing");
    if (!playing || !playing->is_boolean()) return "missing \"playing\" (true or false)";
    d.playing = playing->get<bool>();
    const auto real = [&](const char* key, double lo, double hi, double& out) -> std::string {
      const Json* v = member(key);
      if (!v || !v->is_number()) return std::string("missing \"") + key + "\" (a number)";
      out = v->get<double>();
      if (!(out >= lo && out <= hi)) return std::string("\"") + key + "\" out of range";
      return "";
    };
    if (std::string error = real("speed", -2.0, 2.0, d.speed); !error.empty()) return error;
    if (std::string error = real("loop_in", 0.0, 1.0, d.loop_in); !error.empty()) return error;
    if (std::string error = real("loop_out", 0.0, 1.0, d.loop_out); !error.empty()) return error;
    return real("position", 0.0, 1e12, d.position);
  }
  if (source == "stand_in") {
    e.kind = LoggedKind::stand_in;
    if (const Json* input = member("input"); input && !line_number(*input, e.stand_in_input))
      return "\"input\" must be an input's number (0 or more)";
    const Json* frame = member("frame");
    if (!frame || !line_number(*frame, e.frame)) return "missing \"frame\" (a frame number, 0 or more)";
    const Json* count = member("count");
    if (!count || !line_number(*count, e.count) || e.count < 1 || e.count > (std::int64_t{1} << 32))
      return "missing \"count\" (the frames stood in for, 1 or more)";
    return "";
  }
  if (source == "tempo") {
    e.kind = LoggedKind::tempo;
    const Json* bpm = member("bpm");
    // Tempo's own range (a tap or a MIDI clock is held to 20 .. 400; Link's is 20 .. 999).
    if (!bpm || !bpm->is_number() || !(bpm->get<double>() >= 1.0 && bpm->get<double>() <= 1000.0))
      return "missing \"bpm\" (a tempo, 1 .. 1000)";
    e.bpm = bpm->get<double>();
    const Json* beats = member("beats");
    if (!beats || !beats->is_number() || !std::isfinite(beats->get<double>()))
      return "missing \"beats\" (the beat count, a number)";
    e.beats = beats->get<double>();
    if (const Json* clock = member("clock")) {
      if (!clock->is_string() || (*clock != "link" && *clock != "audio"))
        return "\"clock\" must be \"link\" or \"audio\"";
      e.audio_clock = *clock == "audio";
    }
    return "";
  }
  if (source == "bindings") {
    e.kind = LoggedKind::bindings;  // a record of what happened; nothing to apply
    return "";
  }
  return "unknown source \"" + live::shortened(source) +
         "\" (param|midi|osc|hid|action|bindings|frame|quality|recording|transport|stand_in|tempo)";
}

}  // namespace

std::string parse_control_log(std::string_view text, std::string_view name, const live::ParamSet& params,
                              std::vector<LoggedEvent>& out) {
  out.clear();
  std::vector<LoggedEvent> events;
  std::int64_t line = 0;
  double previous_t = -INFINITY;
  auto fail = [&](const std::string& what) { return std::string(name) + ":" + std::to_string(line) + ": " + what; };
  for (std::size_t at = 0; at < text.size();) {
    std::size_t end = text.find('\n', at);
    if (end == std::string_view::npos) end = text.size();
    const std::string_view content = text.substr(at, end - at);
    at = end + 1;
    ++line;
    if (content.find_first_not_of(" \t\r") == std::string_view::npos) continue;
    LoggedEvent e;
    // Every exception the JSON library throws (a syntax error, a number that
    // overflows a double, a value of the wrong type) is this line's one message.
    try {
      const Json j = Json::parse(content);
      if (!j.is_object()) return fail("expected a JSON object");
      if (std::string error = read_event(j, line, params, events, e); !error.empty()) return fail(error);
    } catch (const Json::parse_error& error) {
      return fail("not JSON (" + library_message(error.what()) + ")");
    } catch (const Json::exception& error) {
      return fail(library_message(error.what()));
    }
    if (e.t < previous_t) return fail("\"t\" goes back in time (events must be in order)");
    previous_t = e.t;
    events.push_back(std::move(e));
  }
  out = std::move(events);
  return "";
}

std::string read_control_log(const std::filesystem::path& path, const live::ParamSet& params,
                             std::vector<LoggedEvent>& out) {
  out.clear();
  std::string text;
  if (std::string error = read_text_file(path, text); !error.empty()) return error;
  return parse_control_log(text, path.string(), params, out);
}

ControlReplay::ControlReplay(std::vector<LoggedEvent> events) : events_(std::move(events)) {
  for (const LoggedEvent& e : events_) {
    if (e.kind == LoggedKind::frame) frame_times_.push_back(e.t);
    if (e.kind == LoggedKind::quality) quality_.push_back({e.frame, e.level});
    if (e.kind == LoggedKind::recording_gap) gaps_.push_back(e.frame);
    if (e.kind == LoggedKind::transport) transport_.push_back(e.transport);
    if (e.kind == LoggedKind::action) action_lines_.push_back({e.line, e.input});
    AudioSource source{};
    if (e.kind == LoggedKind::param && audio_source_of_cause(e.cause, source)) audio_params_.push_back({source, e.param});
    if (e.kind == LoggedKind::action && audio_source_of_cause(e.action.cause, source))
      audio_actions_[static_cast<std::size_t>(source)] = true;
  }
  std::sort(audio_params_.begin(), audio_params_.end());
  audio_params_.erase(std::unique(audio_params_.begin(), audio_params_.end()), audio_params_.end());
  std::sort(action_lines_.begin(), action_lines_.end(),
            [](const ActionLine& a, const ActionLine& b) { return a.line < b.line; });
}

bool ControlReplay::holds_audio(AudioSource source, live::ParamId param) const {
  return std::binary_search(audio_params_.begin(), audio_params_.end(), std::pair{source, param});
}

std::vector<TransportLine> ControlReplay::transport_decisions_of(std::int64_t input) const {
  std::vector<TransportLine> lines;
  for (const TransportLine& line : transport_)
    if (line.input == input) lines.push_back(line);
  return lines;
}

std::vector<std::int64_t> ControlReplay::stand_ins_of(std::int64_t input) const {
  std::vector<std::int64_t> frames;
  for (const LoggedEvent& e : events_)
    if (e.kind == LoggedKind::stand_in && e.stand_in_input == input)
      for (std::int64_t n = e.frame; n < e.frame + e.count; ++n) frames.push_back(n);
  std::sort(frames.begin(), frames.end());
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  return frames;
}

std::size_t ControlReplay::feed_until(double t, std::int64_t now_ns, ControlRouter& router) {
  std::size_t fed = 0;
  // A recorded show is fed by its frame lines, not by t: a frozen clock
  // presents one t for many frames, so the lines of a change made while
  // frozen and of the release share the freeze's t with every frame before
  // them, and fed by t they would all be applied at the first frozen frame.
  const bool by_frame = !frame_times_.empty();
  while (next_ < events_.size() && (by_frame || events_[next_].t <= t)) {
    const LoggedEvent& e = events_[next_++];
    ++fed;
    if (e.kind == LoggedKind::frame && by_frame) break;  // this frame's lines end at its frame line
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
      case LoggedKind::tempo:
        // The outside clock's tempo and phase (Link's, or the tempo heard) as live had them at this frame, at the render clock's time of it.
        router.tempo().follow(now_ns, e.bpm, e.beats, e.audio_clock ? Tempo::Source::audio : Tempo::Source::link);
        break;
      case LoggedKind::bindings:
      case LoggedKind::frame:
      case LoggedKind::quality:        // the engine follows these by frame (render_show)
      case LoggedKind::recording_gap:
      case LoggedKind::transport:  // the clip transport follows these by frame (render_show)
      case LoggedKind::stand_in: break;  // the engine follows these by frame (render_show)
    }
  }
  return fed;
}

}  // namespace cubism::controllers
