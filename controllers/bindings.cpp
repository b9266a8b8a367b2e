#include "controllers/bindings.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <sstream>

#include <toml++/toml.h>

#include "controllers/hid_input.hpp"
#include "controllers/text_file.hpp"
#include "live/echo.hpp"

namespace cubism::controllers {

namespace {

constexpr double kCurveSteepness = 4.0;

// The shortest text that reads back as exactly `value`.
std::string number_text(double value) {
  if (value == 0.0) value = 0.0;  // -0 would be written "-0", which TOML reads back as the integer 0
  char text[32];
  const auto result = std::to_chars(text, text + sizeof text, value);
  return std::string(text, result.ptr);
}

std::string at(std::string_view name, const toml::source_region& where, std::string_view what) {
  return error_at(name, static_cast<long>(where.begin.line), static_cast<long>(where.begin.column), what);
}

bool parse_midi_type(std::string_view text, MidiType& out) {
  if (text == "cc") out = MidiType::control_change;
  else if (text == "note") out = MidiType::note_on;
  else if (text == "pitch_bend") out = MidiType::pitch_bend;
  else if (text == "program") out = MidiType::program_change;
  else return false;
  return true;
}

std::string_view midi_type_name(MidiType type) {
  switch (type) {
    case MidiType::control_change: return "cc";
    case MidiType::note_on: return "note";
    case MidiType::pitch_bend: return "pitch_bend";
    case MidiType::program_change: return "program";
    default: return "?";
  }
}

bool parse_curve(std::string_view text, ControlCurve& out) {
  if (text == "linear") out = ControlCurve::linear;
  else if (text == "exponential") out = ControlCurve::exponential;
  else if (text == "logarithmic") out = ControlCurve::logarithmic;
  else return false;
  return true;
}

std::string_view curve_name(ControlCurve curve) {
  switch (curve) {
    case ControlCurve::linear: return "linear";
    case ControlCurve::exponential: return "exponential";
    case ControlCurve::logarithmic: return "logarithmic";
  }
  return "linear";
}

// Reads one [[binding]] table; returns an error line or "".
std::string read_binding(const toml::table& table, std::string_view name, Binding& b) {
  static constexpr std::string_view kKeys[] = {"midi",  "channel", "number", "bits",     "port",      "hid",
                                               "field", "offset",  "bit",    "width",    "signed",    "min",
                                               "max",   "centred", "dead_zone", "param", "action", "target",
                                               "range", "invert",  "curve",  "pickup",
                                               "feedback", "audio", "attack", "release", "smoothing",
                                               "gate"};
  for (const auto& [key, node] : table) {
    if (std::find(std::begin(kKeys), std::end(kKeys), key.str()) == std::end(kKeys))
      return at(name, key.source(), "unknown key `" + live::shortened(key.str()) + "`");
  }
  auto wrong = [&](std::string_view key, std::string_view what) {
    const toml::node* node = table.get(key);
    return at(name, node ? node->source() : table.source(), std::string(key) + ": " + std::string(what));
  };
  auto integer = [&](std::string_view key, int low, int high, int& out) -> std::string {
    const toml::node* node = table.get(key);
    if (!node) return "";
    const auto value = node->value<std::int64_t>();
    if (!value || !node->is_integer()) return wrong(key, "expected an integer");
    if (*value < low || *value > high)
      return wrong(key, "must be " + std::to_string(low) + " .. " + std::to_string(high));
    out = static_cast<int>(*value);
    return "";
  };
  auto number = [&](std::string_view key, double& out) -> std::string {
    const toml::node* node = table.get(key);
    if (!node) return "";
    if (!node->is_number()) return wrong(key, "expected a number");
    const double value = *node->value<double>();
    if (!std::isfinite(value)) return wrong(key, "expected a finite number");
    out = value;
    return "";
  };
  auto boolean = [&](std::string_view key, bool& out) -> std::string {
    const toml::node* node = table.get(key);
    if (!node) return "";
    if (!node->is_boolean()) return wrong(key, "expected true or false");
    out = *node->value<bool>();
    return "";
  };
  auto text = [&](std::string_view key, std::string& out) -> std::string {
    const toml::node* node = table.get(key);
    if (!node) return "";
    if (!node->is_string()) return wrong(key, "expected a string");
    out = *node->value<std::string>();
    return "";
  };

  b.line = static_cast<int>(table.source().begin.line);
  std::string midi, audio;
  std::string error = text("midi", midi) + text("hid", b.hid_device) + text("audio", audio);
  if (!error.empty()) return error;
  if (!midi.empty() + !b.hid_device.empty() + !audio.empty() != 1)
    return at(name, table.source(), "a binding needs exactly one of `midi`, `hid` or `audio`");
  static constexpr std::string_view kAudioKeys[] = {"attack", "release", "smoothing", "gate"};
  if (audio.empty()) {
    for (const std::string_view key : kAudioKeys)
      if (table.contains(key)) return wrong(key, "is for an `audio` binding");
  }
  if (!audio.empty()) {
    AudioSource source{};
    if (!parse_audio_source(audio, source))
      return wrong("audio", "expected level, low, mid, high, onset, beat or bpm");
    b.audio = source;
    // Times in seconds and a gate in 0..1; a number of the wrong kind is named by its key.
    double* const values[] = {&b.attack, &b.release, &b.smoothing, &b.gate};
    for (std::size_t i = 0; i < std::size(kAudioKeys); ++i) {
      if (error = number(kAudioKeys[i], *values[i]); !error.empty()) return error;
      if (!(*values[i] >= 0.0)) return wrong(kAudioKeys[i], i < 3 ? "must be 0 or more (seconds)" : "must be 0 .. 1");
    }
    if (b.gate > 1.0) return wrong("gate", "must be 0 .. 1");
    if (table.contains("pickup")) return wrong("pickup", "is for a MIDI or HID binding (audio drives from its first block)");
  } else if (!midi.empty()) {
    b.device = DeviceKind::midi;
    if (!parse_midi_type(midi, b.midi)) return wrong("midi", "expected cc, note, pitch_bend or program");
    int channel = 0;
    if (error = integer("channel", 1, 16, channel); !error.empty()) return error;
    b.channel = table.contains("channel") ? channel - 1 : -1;
    if (error = integer("number", 0, 127, b.number) + integer("bits", 7, 14, b.bits) + text("port", b.port);
        !error.empty())
      return error;
    if (b.bits != 7 && b.bits != 14) return wrong("bits", "must be 7 or 14");
    if (b.bits == 14 && (b.midi != MidiType::control_change || b.number < 0 || b.number >= 32))
      return wrong("bits", "14-bit needs a cc with number 0 .. 31 (its LSB is number + 32)");
    if ((b.midi == MidiType::control_change || b.midi == MidiType::note_on) && b.number < 0)
      return at(name, table.source(), "a cc or note binding needs `number`");
  } else {
    b.device = DeviceKind::hid;
    // Kept in the form device events name devices by, which the router compares as text.
    HidSelector selector;
    if (const std::string why = parse_hid_selector(b.hid_device, selector); !why.empty()) return wrong("hid", why);
    b.hid_device = selector.text();
    if (error = text("field", b.hid_field_name); !error.empty()) return error;
    if (!b.hid_field_name.empty()) {
      if (!gamepad_field(b.hid_field_name, b.field))
        return wrong("field", "unknown gamepad field (left_x, left_y, right_x, right_y, button_1 .. button_16)");
    } else {
      if (!table.contains("offset")) return at(name, table.source(), "a hid binding needs `field` or `offset`");
      if (error = integer("offset", 0, static_cast<int>(DeviceEvent::kMaxBytes) - 1, b.field.offset) +
                  integer("bit", 0, 7, b.field.bit) + integer("width", 1, 32, b.field.width) +
                  boolean("signed", b.field.is_signed) + number("min", b.field.min) + number("max", b.field.max) +
                  boolean("centred", b.field.centred);
          !error.empty())
        return error;
      if (!(b.field.max > b.field.min) || !std::isfinite(b.field.max - b.field.min))
        return wrong("max", "must be above min (and max - min a finite number)");
    }
    if (error = number("dead_zone", b.dead_zone); !error.empty()) return error;
    if (!(b.dead_zone >= 0.0 && b.dead_zone < 0.5)) return wrong("dead_zone", "must be 0 .. 0.5 (a fraction of the range)");
  }

  std::string action;
  // An input's target may be its number (target = 2) as well as its name.
  if (const toml::node* target = table.get("target"); target && target->is_integer()) {
    const std::int64_t number = target->as_integer()->get();
    if (!(number >= 0 && number <= 999)) return wrong("target", "an input's number must be 0 .. 999");
    b.target = std::to_string(number);
    if (error = text("param", b.param) + text("action", action); !error.empty()) return error;
  } else if (error = text("param", b.param) + text("action", action) + text("target", b.target); !error.empty()) {
    return error;
  }
  if (b.param.empty() == action.empty()) return at(name, table.source(), "a binding needs `param` or `action`, not both");
  if (b.audio && !action.empty() && !is_trigger(*b.audio))
    return wrong("action", "audio." + std::string(to_string(*b.audio)) +
                               " is continuous: only a trigger (audio = \"onset\" or \"beat\") drives an action");
  if (!action.empty() && !parse_action(action, b.action))
    return wrong("action", "expected freeze, style, preset, tap, play, pause, restart, cue_point, jump, input, cue or reseed");
  if (b.action == ActionKind::preset && b.target.empty()) return wrong("action", "a preset action needs `target`");
  if ((b.action == ActionKind::cue_point || b.action == ActionKind::jump) && !b.target.empty() &&
      !(b.target.size() == 1 && b.target[0] >= '0' && b.target[0] <= '7'))
    return wrong("target", "a cue point is 0 .. 7");
  if ((b.action == ActionKind::input || b.action == ActionKind::cue) && b.target.empty())
    return wrong("action", "an input or cue action needs `target` (the input's number or name)");

  if (const toml::node* range = table.get("range")) {
    const toml::array* pair = range->as_array();
    if (!pair || pair->size() != 2 || !(*pair)[0].is_number() || !(*pair)[1].is_number())
      return wrong("range", "expected [low, high], two numbers in 0 .. 1");
    b.range_low = *(*pair)[0].value<double>();
    b.range_high = *(*pair)[1].value<double>();
    if (!(b.range_low >= 0.0 && b.range_low <= 1.0 && b.range_high >= 0.0 && b.range_high <= 1.0))
      return wrong("range", "low and high must lie in 0 .. 1");
  }
  std::string curve;
  if (error = boolean("invert", b.invert) + text("curve", curve) + boolean("pickup", b.pickup); !error.empty())
    return error;
  if (!curve.empty() && !parse_curve(curve, b.curve)) return wrong("curve", "expected linear, exponential or logarithmic");
  if (error = boolean("feedback", b.feedback); !error.empty()) return error;
  if (b.feedback && (b.audio || b.device != DeviceKind::midi || b.param.empty() || b.midi == MidiType::program_change))
    return wrong("feedback", "is for a MIDI cc, note or pitch_bend binding to a `param`");
  return "";
}

}  // namespace

bool parse_action(std::string_view text, ActionKind& out) {
  if (text == "freeze") out = ActionKind::freeze;
  else if (text == "style") out = ActionKind::style;
  else if (text == "preset") out = ActionKind::preset;
  else if (text == "tap") out = ActionKind::tap;
  else if (text == "play") out = ActionKind::play;
  else if (text == "pause") out = ActionKind::pause;
  else if (text == "restart") out = ActionKind::restart;
  else if (text == "cue_point") out = ActionKind::cue_point;
  else if (text == "jump") out = ActionKind::jump;
  else if (text == "input") out = ActionKind::input;
  else if (text == "cue") out = ActionKind::cue;
  else if (text == "reseed") out = ActionKind::reseed;
  else return false;
  return true;
}

std::string_view to_string(ActionKind action) {
  switch (action) {
    case ActionKind::none: return "none";
    case ActionKind::freeze: return "freeze";
    case ActionKind::style: return "style";
    case ActionKind::preset: return "preset";
    case ActionKind::tap: return "tap";
    case ActionKind::play: return "play";
    case ActionKind::pause: return "pause";
    case ActionKind::restart: return "restart";
    case ActionKind::cue_point: return "cue_point";
    case ActionKind::jump: return "jump";
    case ActionKind::input: return "input";
    case ActionKind::cue: return "cue";
    case ActionKind::reseed: return "reseed";
  }
  return "none";
}

double Binding::shape(double position) const {
  double p = std::clamp(position, 0.0, 1.0);
  if (invert) p = 1.0 - p;
  switch (curve) {
    case ControlCurve::linear: break;
    case ControlCurve::exponential: p = (std::exp(kCurveSteepness * p) - 1.0) / (std::exp(kCurveSteepness) - 1.0); break;
    case ControlCurve::logarithmic: p = std::log1p(p * (std::exp(kCurveSteepness) - 1.0)) / kCurveSteepness; break;
  }
  return range_low + p * (range_high - range_low);
}

double Binding::unshape(double unit) const {
  const double span = range_high - range_low;
  double p = span == 0.0 ? 0.0 : std::clamp((unit - range_low) / span, 0.0, 1.0);
  if (!std::isfinite(p)) p = 0.0;
  switch (curve) {
    case ControlCurve::linear: break;
    case ControlCurve::exponential: p = std::log1p(p * (std::exp(kCurveSteepness) - 1.0)) / kCurveSteepness; break;
    case ControlCurve::logarithmic: p = (std::exp(kCurveSteepness * p) - 1.0) / (std::exp(kCurveSteepness) - 1.0); break;
  }
  if (invert) p = 1.0 - p;
  return std::clamp(p, 0.0, 1.0);
}

bool Binding::matches(const MidiMessage& m, std::string_view port_name) const {
  if (audio || device != DeviceKind::midi) return false;
  if (!port.empty() && port != port_name) return false;
  if (channel >= 0 && channel != m.channel) return false;
  switch (midi) {
    case MidiType::control_change:
      if (m.type != MidiType::control_change) return false;
      if (bits == 14) return m.in_pair && m.pair_number == number;
      return m.number == number;
    case MidiType::note_on:
      return (m.type == MidiType::note_on || m.type == MidiType::note_off) && m.number == number;
    case MidiType::pitch_bend: return m.type == MidiType::pitch_bend;
    case MidiType::program_change: return m.type == MidiType::program_change && (number < 0 || m.number == number);
    default: return false;
  }
}

std::string parse_bindings(std::string_view text, std::string_view name, Bindings& out) {
  if (std::string error = check_toml_headers(text, name); !error.empty()) return error;
  toml::table root;
  try {
    root = toml::parse(text, name);
  } catch (const toml::parse_error& e) {
    return at(name, e.source(), library_message(e.description()));
  }
  Bindings parsed;
  for (const auto& [key, node] : root) {
    if (key.str() != "binding") return at(name, key.source(), "unknown table `" + live::shortened(key.str()) + "` (expected [[binding]])");
    const toml::array* list = node.as_array();
    if (!list) return at(name, node.source(), "`binding` must be an array of tables: [[binding]]");
    for (const toml::node& entry : *list) {
      const toml::table* table = entry.as_table();
      if (!table) return at(name, entry.source(), "expected a [[binding]] table");
      Binding binding;
      if (std::string error = read_binding(*table, name, binding); !error.empty()) return error;
      parsed.list.push_back(std::move(binding));
    }
  }
  out = std::move(parsed);
  return "";
}

std::string load_bindings(const std::filesystem::path& path, Bindings& out) {
  std::string text;
  if (std::string error = read_text_file(path, text); !error.empty()) return error;
  return parse_bindings(text, path.string(), out);
}

std::string format_bindings(const Bindings& bindings) {
  std::ostringstream o;
  o << "# Cubism bindings: device events to parameters and actions (docs/formats.md).\n";
  for (const Binding& b : bindings.list) {
    o << "\n[[binding]]\n";
    if (b.audio) {
      o << "audio = \"" << to_string(*b.audio) << "\"\n";
    } else if (b.device == DeviceKind::midi) {
      o << "midi = \"" << midi_type_name(b.midi) << "\"\n";
      if (b.channel >= 0) o << "channel = " << b.channel + 1 << "\n";
      if (b.number >= 0) o << "number = " << b.number << "\n";
      if (b.bits != 7) o << "bits = " << b.bits << "\n";
      if (!b.port.empty()) o << "port = " << toml::value<std::string>(b.port) << "\n";
    } else {
      o << "hid = " << toml::value<std::string>(b.hid_device) << "\n";  // a serial may hold any character
      if (!b.hid_field_name.empty()) {
        o << "field = \"" << b.hid_field_name << "\"\n";
      } else {
        o << "offset = " << b.field.offset << "\nbit = " << b.field.bit << "\nwidth = " << b.field.width
          << "\nsigned = " << (b.field.is_signed ? "true" : "false") << "\nmin = " << number_text(b.field.min)
          << "\nmax = " << number_text(b.field.max) << "\ncentred = " << (b.field.centred ? "true" : "false") << "\n";
      }
      if (b.dead_zone > 0) o << "dead_zone = " << number_text(b.dead_zone) << "\n";
    }
    if (!b.param.empty()) {
      o << "param = " << toml::value<std::string>(b.param) << "\n";
    } else {
      o << "action = \"" << to_string(b.action) << "\"\n";
      if (!b.target.empty()) o << "target = " << toml::value<std::string>(b.target) << "\n";
    }
    if (b.range_low != 0.0 || b.range_high != 1.0) o << "range = [" << number_text(b.range_low) << ", " << number_text(b.range_high) << "]\n";
    if (b.invert) o << "invert = true\n";
    if (b.curve != ControlCurve::linear) o << "curve = \"" << curve_name(b.curve) << "\"\n";
    if (b.audio) {
      const Binding defaults;
      if (b.attack != defaults.attack) o << "attack = " << number_text(b.attack) << "\n";
      if (b.release != defaults.release) o << "release = " << number_text(b.release) << "\n";
      if (b.smoothing != defaults.smoothing) o << "smoothing = " << number_text(b.smoothing) << "\n";
      if (b.gate != defaults.gate) o << "gate = " << number_text(b.gate) << "\n";
      continue;  // no pickup, no feedback
    }
    if (!b.pickup) o << "pickup = false\n";
    if (b.feedback) o << "feedback = true\n";
  }
  return o.str();
}

std::string save_bindings(const std::filesystem::path& path, const Bindings& bindings) {
  return write_text_file_atomically(path, format_bindings(bindings));
}

std::filesystem::path default_bindings_path() {
  if (const char* xdg = std::getenv("XDG_CONFIG_HOME"); xdg && *xdg)
    return std::filesystem::path(xdg) / "cubism" / "bindings.toml";
  const char* home = std::getenv("HOME");
  return std::filesystem::path(home && *home ? home : ".") / ".config" / "cubism" / "bindings.toml";
}

bool gamepad_field(std::string_view name, HidField& out) {
  static constexpr std::string_view kAxes[] = {"left_x", "left_y", "right_x", "right_y"};
  for (int i = 0; i < 4; ++i) {
    if (name == kAxes[i]) {
      out = HidField{i, 0, 8, false, 0.0, 255.0, true};
      return true;
    }
  }
  if (name.substr(0, 7) == "button_") {
    const std::string_view digits = name.substr(7);
    int n = 0;
    const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), n);
    if (error != std::errc() || end != digits.data() + digits.size() || n < 1 || n > 16) return false;
    out = HidField{4 + (n - 1) / 8, (n - 1) % 8, 1, false, 0.0, 1.0, false};
    return true;
  }
  return false;
}

bool read_hid_field(const HidField& field, double dead_zone, const std::uint8_t* report, std::size_t size,
                    double& position) {
  // A field as parse_bindings makes them; anything else (a caller's own) reads nothing.
  if (!(field.offset >= 0 && field.offset < static_cast<int>(DeviceEvent::kMaxBytes) && field.bit >= 0 &&
        field.bit <= 7 && field.width >= 1 && field.width <= 32 && field.max > field.min &&
        std::isfinite(field.max - field.min) && dead_zone >= 0.0 && dead_zone < 0.5))
    return false;
  const int last_bit = field.bit + field.width - 1;
  const auto last_byte = static_cast<std::size_t>(field.offset + last_bit / 8);
  if (report == nullptr || last_byte >= size) return false;
  std::uint64_t bits = 0;
  for (std::size_t i = static_cast<std::size_t>(field.offset); i <= last_byte; ++i)
    bits |= static_cast<std::uint64_t>(report[i]) << (8 * (i - static_cast<std::size_t>(field.offset)));
  bits = (bits >> field.bit) & ((1ull << field.width) - 1);
  double raw = static_cast<double>(bits);
  if (field.is_signed && (bits >> (field.width - 1)) & 1u) raw -= static_cast<double>(1ull << field.width);
  double p = std::clamp((raw - field.min) / (field.max - field.min), 0.0, 1.0);
  if (dead_zone > 0.0) {
    if (field.centred) {
      const double off = p - 0.5;
      const double reach = std::max(0.0, std::abs(off) - dead_zone) / (0.5 - dead_zone);
      p = 0.5 + std::copysign(0.5 * reach, off);
    } else {
      p = std::max(0.0, p - dead_zone) / (1.0 - dead_zone);
    }
  }
  position = p;
  return true;
}

}  // namespace cubism::controllers
