// Runtime controls: named, typed, ranged parameters declared once by the
// styles (and shared sections), written through one door, read as one
// immutable snapshot per sliced frame.
#pragma once

#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace cubism::live {

using ParamId = int;

enum class ParamType { real, integer, boolean, choice };
enum class ReadAt { slice, ingest };  // docs/architecture.md, "Time"
enum class Curve { linear, exponential };  // how a 0..1 controller maps onto the range

struct ParamSpec {
  std::string name;  // full name: "mosaic.zoom", "mosaic.zoom.var", layer b's "b.mosaic.zoom"
  ParamType type = ParamType::real;
  double min = 0.0;
  double max = 1.0;
  double default_value = 0.0;
  std::string unit;
  std::string description;  // one line
  ReadAt read_at = ReadAt::slice;
  Curve curve = Curve::linear;
  std::vector<std::string> choices;  // names of the values of a `choice` parameter
  ParamId variance_of = -1;          // for a ".var" partner: the mean it perturbs
  ParamId variance = -1;             // for a mean: its ".var" partner, if any
  // The part of [min, max] a control's travel covers and a value applied
  // is held to (ParamSet::set_usable_range): min..max unless what the cube
  // holds makes the rest of the range do nothing (docs/architecture.md, "Time").
  double usable_min = 0.0;
  double usable_max = 1.0;
  // A value with nothing between its neighbours (a seed: 7 and 8 pick
  // unrelated choices): a preset's crossfade jumps to it half way through,
  // as a choice's does, instead of stepping through the values between.
  bool stepped = false;
};

// The values of every parameter at one moment. Copying into an existing
// snapshot of the same set does not allocate.
class ParamSnapshot {
 public:
  double operator[](ParamId id) const { return values_[static_cast<std::size_t>(id)]; }
  float real(ParamId id) const { return static_cast<float>(values_[static_cast<std::size_t>(id)]); }
  int integer(ParamId id) const { return static_cast<int>(values_[static_cast<std::size_t>(id)]); }
  bool boolean(ParamId id) const { return values_[static_cast<std::size_t>(id)] != 0.0; }
  std::size_t size() const { return values_.size(); }

 private:
  friend class ParamSet;
  std::vector<double> values_;
};

// Declarations happen once at start-up, before any thread runs. After that,
// post() may be called from any thread; apply_posted() and snapshot() belong
// to the thread that owns the frame loop. No listener ever runs.
class ParamSet {
 public:
  ParamId add_real(std::string name, double min, double max, double default_value, std::string unit,
                   std::string description, ReadAt read_at = ReadAt::slice, Curve curve = Curve::linear);
  // A mean and its ".var" partner (the spread of a per-element random
  // perturbation, 0 .. variance_max). Returns the mean's id; the
  // partner is spec(id).variance.
  ParamId add_real_with_variance(std::string name, double min, double max, double default_value,
                                 double variance_max, double variance_default, std::string unit, std::string description,
                                 ReadAt read_at = ReadAt::slice);
  ParamId add_integer(std::string name, int min, int max, int default_value, std::string description,
                      ReadAt read_at = ReadAt::slice);
  ParamId add_boolean(std::string name, bool default_value, std::string description,
                      ReadAt read_at = ReadAt::slice);
  // A style's seed ("STYLE.seed"): an integer 0 .. kSeedMax, default 0 (the
  // run's own seed, live/stable_random.hpp `reseeded`), stepped (above);
  // the `reseed` action steps it by one.
  static constexpr int kSeedMax = 65535;
  ParamId add_seed(std::string name, std::string description, ReadAt read_at);
  ParamId add_choice(std::string name, std::vector<std::string> choices, int default_index,
                     std::string description, ReadAt read_at = ReadAt::slice);

  // While set (start-up), every name declared gets this prefix: a second
  // layer's styles declare their controls as "b.style.param" (docs/architecture.md, "Names").
  void set_prefix(std::string prefix) { prefix_ = std::move(prefix); }
  std::optional<ParamId> find(std::string_view name) const;
  const ParamSpec& spec(ParamId id) const { return specs_[static_cast<std::size_t>(id)]; }
  const std::vector<ParamSpec>& specs() const { return specs_; }
  std::size_t size() const { return specs_.size(); }

  // Parses and sets "NAME=VALUE" as given on a command line or in a preset.
  // Returns an empty string on success, else one line naming what is wrong
  // (unknown parameter, not a number, out of range, unknown choice); the
  // current value is then kept.
  std::string set_text(std::string_view assignment);
  // Sets a value directly (start-up, main thread). Out of range is an error as above.
  // Both hold an accepted value to the usable range (set_usable_range).
  std::string set(ParamId id, double value);
  // As set_text and set, without setting: "" and the parsed id and value, or the error.
  std::string parse_text(std::string_view assignment, ParamId& id, double& value) const;
  std::string parse_value(const std::string& name, const std::string& text, ParamId& id, double& value) const;
  std::string check(ParamId id, double value) const;
  double value(ParamId id) const { return values_[static_cast<std::size_t>(id)]; }
  // The value last asked for, within [min, max] but not held to the usable
  // range: value() unless one beyond it was asked (--set, a preset, OSC
  // /raw) and value() is its end. The performer's panel says so (a time
  // offset reaching further back than the cube keeps).
  double asked(ParamId id) const { return asked_[static_cast<std::size_t>(id)]; }
  // Main thread: sets `value` held to the usable range (as set()), and what
  // was asked (asked()) as it came, held to [min, max] only. The control
  // router's one write.
  void set_asked(ParamId id, double value);
  // The value as text: a choice's name, "true"/"false", or a number.
  std::string format(ParamId id, double value) const;

  // 0..1 mapped onto the parameter's whole declared range through its
  // curve (exponential: equal steps multiply, for ranges that start above 0),
  // rounded for integers, booleans and choices, and held to the usable
  // range. Outside 0..1 is clamped. Controllers use from_control below.
  double from_unit(ParamId id, double unit) const;
  // The inverse: where `value` sits in 0..1 of the whole range.
  double to_unit(ParamId id, double value) const;
  // Clamped into the usable range and rounded as the type requires.
  double clamp(ParamId id, double value) const { return clamp_to_range(spec(id), value); }

  // Start-up, before any thread runs: the part of the range a control's
  // travel covers (docs/architecture.md, "Time": a time offset beyond what
  // the cube holds would show the same frame). Cut to [min, max] (lo > hi or
  // NaN: the whole range again); the current value is what was last asked
  // (asked()), clamped into it; a default held so is asked as held.
  // Values are still checked against [min, max] (a preset, a control log
  // and --set stay valid as written) and held to the usable range when applied.
  void set_usable_range(ParamId id, double lo, double hi);
  // A controller's 0..1 position mapped onto the usable range (as from_unit
  // maps onto the whole range): what MIDI, HID, OSC's normalised values and
  // LFOs drive. to_control is its inverse (soft takeover, feedback).
  double from_control(ParamId id, double unit) const;
  double to_control(ParamId id, double value) const;

  // Any thread: queue a change, clamped into the usable range. Applied by apply_posted().
  void post(ParamId id, double value);
  // Owner thread: applies queued changes in the order they were posted.
  // Returns how many were applied.
  std::size_t apply_posted();

  void snapshot(ParamSnapshot& out) const;

 private:
  ParamId add(ParamSpec spec);
  double clamp_to_range(const ParamSpec& spec, double value) const;

  std::vector<ParamSpec> specs_;
  std::vector<double> values_;
  std::vector<double> asked_;  // asked(): values_ before the usable range held them
  std::string prefix_;

  struct Posted {
    ParamId id;
    double value;
  };
  std::mutex posted_mutex_;
  std::vector<Posted> posted_;   // capacity kept across frames
  std::vector<Posted> applying_; // swapped with posted_ so writers never wait on the apply
};

}  // namespace cubism::live
