#pragma once
// Bindings are data: a TOML file maps device events to parameters and
// actions. Learn mode writes it; the frame loop reloads it when it changes.
//
//   [[binding]]                 # a knob on CC 20, channel 1, sweeping the whole range
//   midi = "cc"                 # cc | note | pitch_bend | program
//   channel = 1                 # 1..16; omitted: any channel
//   number = 20                 # CC number or note; omitted for pitch_bend and program
//   bits = 7                    # 7, or 14 for an MSB/LSB pair (number < 32)
//   param = "mosaic.zoom"
//   range = [0.0, 1.0]          # the part of the parameter's range (in 0..1) the control sweeps
//   invert = false
//   curve = "linear"            # linear | exponential | logarithmic, on the control's position
//   pickup = true               # soft takeover: no jump until the control passes the current value
//   feedback = false            # send the parameter's value back on this CC (LED rings, motor faders)
//
//   [[binding]]                 # a pad recalls a preset
//   midi = "note"
//   number = 36
//   action = "preset"           # freeze | style | preset | tap
//   target = "calm"             # the preset or style name (style: omitted = next)
//
//   [[binding]]                 # a gamepad stick
//   hid = "054c:05c4"           # vendor:product[:serial], hex
//   field = "left_x"            # a field of the built-in gamepad layout, or:
//   # offset = 1  bit = 0  width = 8  signed = false  min = 0  max = 255  centred = true
//   dead_zone = 0.05
//   param = "mosaic.rotation"
//
//   [[binding]]                 # the bass grows the tiles
//   audio = "low"               # level | low | mid | high | bpm (continuous, 0..1); onset | beat (triggers)
//   param = "mosaic.zoom"
//   range = [0.2, 0.9]          # range, invert, curve as above (no pickup, no feedback)
//   attack = 0.01               # seconds: the time constant of a rise
//   release = 0.25              # seconds: of a fall (a trigger's burst: how long it decays)
//   smoothing = 0.0             # seconds: one more low-pass after attack and release, 0: none
//   gate = 0.1                  # 0..1: a source value below it counts as 0
//
//   [[binding]]                 # every beat, the next style
//   audio = "beat"              # a trigger may drive an action; a continuous source may not
//   action = "style"
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "controllers/audio_source.hpp"
#include "controllers/device_event.hpp"
#include "controllers/midi_message.hpp"

namespace cubism::controllers {

// play, pause, restart, cue_point, jump: a clip's transport (--transport);
// cue_point and jump name the cue (0 .. 7) by `target` or value.
// input: trigger an input of the bank (target N or NAME, "b." first for
// layer b); cue: mark the input to come (app/input_bank.hpp).
enum class ActionKind : std::uint8_t { none, freeze, style, preset, tap, play, pause, restart, cue_point, jump, input, cue };
enum class ControlCurve : std::uint8_t { linear, exponential, logarithmic };

// Where an axis or button sits in a HID input report.
struct HidField {
  int offset = 0;         // byte
  int bit = 0;            // first bit within that byte, 0 = least significant
  int width = 8;          // bits, 1..32, little-endian across bytes
  bool is_signed = false;
  double min = 0.0;       // the field's logical range
  double max = 255.0;
  bool centred = false;   // a stick: rests mid-range; the dead zone is about the centre
};

struct Binding {
  DeviceKind device = DeviceKind::midi;
  // MIDI
  MidiType midi = MidiType::control_change;
  int channel = -1;   // 0..15, -1: any
  int number = -1;    // -1: any (pitch bend, program)
  int bits = 7;
  std::string port;   // only events from this port; empty: any
  // HID
  std::string hid_device;  // "vvvv:pppp" or "vvvv:pppp:serial"
  std::string hid_field_name;
  HidField field;
  double dead_zone = 0.0;
  // Audio: the analysis's source this binding follows (nullopt: a MIDI or
  // HID binding; `device` then says which). Shaped per analysed block
  // (ControlRouter::hear) by a follower: a value below `gate` counts as 0,
  // rises with time constant `attack` and falls with `release` (seconds),
  // then passes a one-pole low-pass of time constant `smoothing` (0: none).
  // A trigger bound to a parameter jumps to 1 on its block and decays with
  // `release` (attack and gate unused).
  std::optional<AudioSource> audio;
  double attack = 0.01, release = 0.25, smoothing = 0.0, gate = 0.0;
  // target: a parameter or an action
  std::string param;
  ActionKind action = ActionKind::none;
  std::string target;
  double range_low = 0.0, range_high = 1.0;
  bool invert = false;
  ControlCurve curve = ControlCurve::linear;
  bool pickup = true;
  bool feedback = false;  // MIDI cc, note, pitch_bend to a parameter: its value goes back on the same control

  int line = 0;  // where it was declared, for messages

  // The control's 0..1 position shaped by invert, curve and range: the unit
  // value handed to the parameter.
  double shape(double position) const;
  // The inverse, for feedback: where the control sits (0..1) to show `unit`
  // (a unit value outside the binding's range: its nearest end).
  double unshape(double unit) const;
  // Only a MIDI binding matches a MIDI message (never an audio one).
  bool matches(const MidiMessage& m, std::string_view port_name) const;
};

struct Bindings {
  std::vector<Binding> list;
};

// Parses TOML text. On failure returns "NAME:LINE:COLUMN: what is wrong" and leaves `out` untouched.
std::string parse_bindings(std::string_view text, std::string_view name, Bindings& out);
// Reads and parses a file; same contract.
std::string load_bindings(const std::filesystem::path& path, Bindings& out);
// TOML text that parse_bindings reads back to the same bindings.
std::string format_bindings(const Bindings& bindings);
// Writes format_bindings atomically (a temporary file, then rename).
std::string save_bindings(const std::filesystem::path& path, const Bindings& bindings);

// $XDG_CONFIG_HOME/cubism/bindings.toml (or ~/.config/cubism/bindings.toml).
std::filesystem::path default_bindings_path();

// The built-in generic gamepad layout: field name -> place in the report.
// Axes left_x, left_y, right_x, right_y (bytes 0..3, 0..255, centre 128);
// buttons button_1 .. button_16 (bits of bytes 4 and 5). false if unknown.
bool gamepad_field(std::string_view name, HidField& out);

// Reads a field from a report as its 0..1 position, with the dead zone (a
// fraction of the range) about the centre for centred fields, at the low end
// otherwise; outside it the rest of the travel is rescaled to stay continuous.
// false if the report is too short, or the field or dead zone is not one
// parse_bindings accepts (offset 0..63, bit 0..7, width 1..32, finite
// max > min, dead zone 0 .. 0.5).
bool read_hid_field(const HidField& field, double dead_zone, const std::uint8_t* report, std::size_t size,
                    double& position);

std::string_view to_string(ActionKind action);
// The action a name gives (to_string's inverse, "none" left out); false for an unknown name.
bool parse_action(std::string_view text, ActionKind& out);

}  // namespace cubism::controllers
