#include "controllers/control_router.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>

#include "live/echo.hpp"

namespace cubism::controllers {

namespace {

// Soft takeover: a control within this distance (in 0..1) of the value picks it up.
constexpr double kPickupTolerance = 0.6 / 127.0;

// An audio follower's value below this is 0: a decay ends instead of writing ever smaller changes.
constexpr double kAudioSilence = 1e-6;
// Learn from sound: how far a band must rise, and for how many blocks running it must lead.
constexpr float kLearnRise = 0.4f;
constexpr float kLearnTie = 0.05f;
constexpr int kLearnBlocks = 3;

// The part of a step a one-pole filter of time constant `tau` moves (0: all of it).
double step_of(double dt, double tau) { return tau > 0.0 ? 1.0 - std::exp(-dt / tau) : 1.0; }

double source_value(const audio::AudioFeatures& f, AudioSource source) {
  double v = 0.0;
  switch (source) {
    case AudioSource::level: v = f.level; break;
    case AudioSource::low: v = f.low; break;
    case AudioSource::mid: v = f.mid; break;
    case AudioSource::high: v = f.high; break;
    case AudioSource::onset: v = f.onset ? 1.0 : 0.0; break;
    case AudioSource::beat: v = f.beat ? 1.0 : 0.0; break;
    case AudioSource::bpm: v = f.tempo; break;
  }
  return std::isfinite(v) ? std::clamp(v, 0.0, 1.0) : 0.0;
}

bool is_continuous(const Binding& b) {
  return b.device == DeviceKind::hid ? b.field.width > 1
                                     : b.midi == MidiType::control_change || b.midi == MidiType::pitch_bend;
}

}  // namespace

ControlRouter::ControlRouter(live::ParamSet& params)
    : params_(params),
      pending_(params.size(), 0.0),
      asked_(params.size(), 0.0),
      pending_cause_(params.size(), -1),
      touched_(params.size(), 0),
      lfos_(params.size()),
      fades_(params.size()) {
  touched_order_.reserve(params.size());
  actions_.reserve(64);
  decoders_.reserve(8);
}

std::string ControlRouter::set_bindings(const Bindings& bindings) {
  std::string errors;
  Bindings kept;
  for (const Binding& b : bindings.list) {
    if (!b.param.empty() && !params_.find(b.param)) {
      errors += (errors.empty() ? "" : "; ") + std::string("binding at line ") + std::to_string(b.line) +
                ": unknown parameter " + live::shortened(b.param);
      continue;
    }
    kept.list.push_back(b);
  }
  bindings_ = std::move(kept);
  states_.assign(bindings_.list.size(), {});
  for (std::size_t i = 0; i < bindings_.list.size(); ++i)
    if (!bindings_.list[i].param.empty()) states_[i].id = *params_.find(bindings_.list[i].param);
  return errors;
}

void ControlRouter::monitor(const char* format, ...) {
  char line[128];
  va_list args;
  va_start(args, format);
  std::vsnprintf(line, sizeof line, format, args);
  va_end(args);
  monitor_[monitor_count_ % kMonitorLines].assign(line);
  ++monitor_count_;
}

void ControlRouter::bad(const char* what, std::string_view detail) {
  ++counters_.bad;
  monitor("bad: %.*s (%s)", static_cast<int>(detail.size()), detail.data(), what);
}

double ControlRouter::pending_or_current(live::ParamId id) const {
  const auto i = static_cast<std::size_t>(id);
  return touched_[i] ? pending_[i] : params_.value(id);
}

void ControlRouter::change(live::ParamId id, double value, std::int64_t cause) {
  if (id < 0 || static_cast<std::size_t>(id) >= pending_.size()) return;
  const auto i = static_cast<std::size_t>(id);
  if (touched_[i]) {
    ++counters_.coalesced;
  } else {
    touched_[i] = 1;
    touched_order_.push_back(id);
  }
  pending_[i] = params_.clamp(id, value);
  asked_[i] = value;
  pending_cause_[i] = cause;
}

void ControlRouter::act(ActionKind kind, double value, std::string_view target, std::int64_t cause) {
  Action& a = actions_.emplace_back();
  a.kind = kind;
  a.value = value;
  a.target.assign(target);
  a.cause = cause;
}

void ControlRouter::set_lfo(live::ParamId id, std::optional<Lfo> lfo) {
  if (id < 0 || static_cast<std::size_t>(id) >= lfos_.size()) return;
  LfoSlot& slot = lfos_[static_cast<std::size_t>(id)];
  slot.active = lfo.has_value();
  if (lfo) {
    slot.lfo = *lfo;
    slot.base_unit = params_.to_control(id, pending_or_current(id));
    slot.last_written = pending_or_current(id);
  }
}

std::optional<Lfo> ControlRouter::lfo(live::ParamId id) const {
  if (id < 0 || static_cast<std::size_t>(id) >= lfos_.size() || !lfos_[static_cast<std::size_t>(id)].active)
    return std::nullopt;
  return lfos_[static_cast<std::size_t>(id)].lfo;
}

void ControlRouter::fade_to(live::ParamId id, double target, double seconds, std::int64_t now_ns, std::int64_t cause) {
  if (id < 0 || static_cast<std::size_t>(id) >= fades_.size()) return;
  FadeSlot& slot = fades_[static_cast<std::size_t>(id)];
  if (!slot.active) ++fading_;
  slot.active = true;
  slot.from = pending_or_current(id);
  slot.to = params_.clamp(id, target);
  slot.start_ns = now_ns;
  slot.duration_ns = seconds > 0.0 ? static_cast<std::int64_t>(seconds * 1e9) : 0;
  slot.cause = cause;
}

void ControlRouter::hear(const audio::AudioFeatures& block) {
  ++counters_.audio_blocks;
  if (block.sample_rate <= 0) return;  // no analysis behind it
  const double dt = 512.0 / block.sample_rate;  // aubio's hop: one block
  if (learning_) learn_from(block);
  for (std::size_t i = 0; i < bindings_.list.size(); ++i) {
    const Binding& b = bindings_.list[i];
    if (!b.audio) continue;
    const AudioSource source = *b.audio;
    const double v = source_value(block, source);
    if (b.action != ActionKind::none) {  // a trigger (parse_bindings allows no other)
      if (v > 0.0) act(b.action, -1.0, b.target, audio_cause(source));
      continue;
    }
    BindingState& state = states_[i];
    if (is_trigger(source)) {
      state.envelope = v > 0.0 ? 1.0 : state.envelope * (b.release > 0.0 ? std::exp(-dt / b.release) : 0.0);
    } else {
      const double gated = v < b.gate ? 0.0 : v;
      state.envelope += (gated - state.envelope) * step_of(dt, gated > state.envelope ? b.attack : b.release);
    }
    if (state.envelope < kAudioSilence) state.envelope = 0.0;
    state.smoothed = b.smoothing > 0.0 ? state.smoothed + (state.envelope - state.smoothed) * step_of(dt, b.smoothing)
                                       : state.envelope;
    if (state.smoothed < kAudioSilence) state.smoothed = 0.0;
    if (state.smoothed == state.sent) continue;
    state.sent = state.smoothed;
    drive(i, state.smoothed, false, audio_cause(source));
  }
}

void ControlRouter::learn_from(const audio::AudioFeatures& f) {
  const std::array<float, 4> value = {f.level, f.low, f.mid, f.high};
  const std::array<float, 4> raw = {f.level_raw, f.low_raw, f.mid_raw, f.high_raw};
  constexpr AudioSource kBands[4] = {AudioSource::level, AudioSource::low, AudioSource::mid, AudioSource::high};
  AudioLearn& l = audio_learn_;
  std::array<float, 4> rise{}, raw_rise{};  // 0 for a value that is not finite
  for (std::size_t k = 0; k < 4; ++k) {
    if (std::isfinite(value[k])) {
      l.lowest[k] = std::min(l.lowest[k], value[k]);
      rise[k] = value[k] - l.lowest[k];
    }
    if (std::isfinite(raw[k])) {
      l.lowest_raw[k] = std::min(l.lowest_raw[k], raw[k]);
      raw_rise[k] = raw[k] - l.lowest_raw[k];
    }
  }
  int winner = -1, candidates = 0;
  for (int k = 1; k < 4; ++k) {
    if (!(rise[k] >= kLearnRise)) continue;
    ++candidates;
    const bool tie = winner >= 0 && std::abs(rise[k] - rise[winner]) <= kLearnTie;
    if (winner < 0 || (tie ? raw_rise[k] > raw_rise[winner] : rise[k] > rise[winner])) winner = k;
  }
  if ((candidates == 3 || candidates == 0) && rise[0] >= kLearnRise) winner = 0;
  if (winner < 0) {
    l.leader = -1;
    l.held = 0;
    return;
  }
  l.held = winner == l.leader ? l.held + 1 : 1;
  l.leader = winner;
  if (l.held < kLearnBlocks) return;

  Binding b;
  b.audio = kBands[winner];
  b.param = params_.spec(*learning_).name;
  std::erase_if(bindings_.list, [&](const Binding& old) { return old.audio && old.param == b.param; });
  bindings_.list.push_back(b);
  set_bindings(Bindings(bindings_));
  monitor("learn: audio.%s -> %s", to_string(*b.audio).data(), b.param.c_str());
  learned_ = b;
  learning_.reset();
}

void ControlRouter::apply(std::int64_t now_ns, std::vector<AppliedChange>& applied, std::vector<Action>& actions) {
  if (fading_ > 0) {
    for (std::size_t i = 0; i < fades_.size(); ++i) {
      FadeSlot& slot = fades_[i];
      if (!slot.active) continue;
      const auto id = static_cast<live::ParamId>(i);
      const bool done = slot.duration_ns <= 0 || now_ns - slot.start_ns >= slot.duration_ns;
      if (touched_[i] || done) {  // another source moved it, or it arrived
        slot.active = false;
        --fading_;
        if (touched_[i]) continue;
      }
      const double s = done ? 1.0 : static_cast<double>(now_ns - slot.start_ns) / static_cast<double>(slot.duration_ns);
      const live::ParamType type = params_.spec(id).type;
      const bool smooth = (type == live::ParamType::real || type == live::ParamType::integer) && !params_.spec(id).stepped;
      const double value = smooth ? slot.from + (slot.to - slot.from) * s : (s >= 0.5 ? slot.to : slot.from);
      // (A value beyond the usable range still moves what was asked: the panel shows how far.)
      if (params_.clamp(id, value) != params_.value(id) || value != params_.asked(id)) change(id, value, slot.cause);
    }
  }
  const double beats = tempo_.beats_at(now_ns);
  for (std::size_t i = 0; i < lfos_.size(); ++i) {
    LfoSlot& slot = lfos_[i];
    if (!slot.active) continue;
    const auto id = static_cast<live::ParamId>(i);
    // Another source moved the parameter: the LFO swings about the new value.
    if (touched_[i]) slot.base_unit = params_.to_control(id, pending_[i]);
    else if (params_.value(id) != slot.last_written) slot.base_unit = params_.to_control(id, params_.value(id));
    const double unit = slot.base_unit + slot.lfo.depth * slot.lfo.value_at(beats);
    const double value = params_.from_control(id, unit);
    if (value != params_.value(id) || touched_[i]) {
      const std::int64_t cause = touched_[i] ? pending_cause_[i] : -1;
      change(id, value, cause);
    }
    slot.last_written = params_.clamp(id, value);
  }

  applied.clear();
  for (const live::ParamId id : touched_order_) {
    const auto i = static_cast<std::size_t>(id);
    touched_[i] = 0;
    const bool same = pending_[i] == params_.value(id);
    params_.set_asked(id, asked_[i]);  // pending_[i], and what was asked beyond the usable range
    if (same) continue;
    applied.push_back({id, pending_[i], pending_cause_[i]});
  }
  touched_order_.clear();
  actions.swap(actions_);
  actions_.clear();
}

bool ControlRouter::take_learned(Binding& out) {
  if (!learned_) return false;
  out = std::move(*learned_);
  learned_.reset();
  return true;
}

MidiDecoder& ControlRouter::decoder_for(std::string_view port) {
  for (PortDecoder& d : decoders_)
    if (d.port == port) return d.decoder;
  PortDecoder& added = decoders_.emplace_back();  // once per port
  added.port.assign(port);
  return added.decoder;
}

void ControlRouter::handle(const DeviceEvent& event, std::int64_t cause, std::int64_t now_ns) {
  if (event.truncated) {
    bad("too long", event.kind == DeviceKind::osc ? event.address.view() : event.device.view());
    return;
  }
  switch (event.kind) {
    case DeviceKind::midi: ++counters_.midi; handle_midi(event, cause, now_ns); break;
    case DeviceKind::osc: ++counters_.osc; handle_osc(event, cause); break;
    case DeviceKind::hid: ++counters_.hid; handle_hid(event, cause); break;
  }
}

void ControlRouter::drive(std::size_t index, double position, bool continuous, std::int64_t cause) {
  const Binding& b = bindings_.list[index];
  BindingState& state = states_[index];
  if (b.action != ActionKind::none) {
    const bool pressed = position >= 0.5;
    if (pressed && !state.pressed) act(b.action, -1.0, b.target, cause);
    state.pressed = pressed;
    return;
  }
  const live::ParamId id = state.id;
  const double target = b.shape(position);
  const double current_value = pending_or_current(id);
  if (continuous && b.pickup) {
    // Someone else moved the parameter since this control last wrote it: pick up again.
    if (state.picked_up && state.wrote && current_value != state.last_written) {
      state.picked_up = false;
      state.last_target = -1.0;  // a crossing counts only from moves after the takeover was lost
    }
    if (!state.picked_up) {
      const double current = params_.to_control(id, current_value);
      const bool near = std::abs(target - current) <= kPickupTolerance;
      const bool crossed = state.last_target >= 0.0 && (state.last_target - current) * (target - current) <= 0.0;
      state.last_target = target;
      if (!near && !crossed) {
        ++counters_.held_for_pickup;
        return;
      }
      state.picked_up = true;
    }
  }
  state.last_target = target;
  const double value = params_.from_control(id, target);
  change(id, value, cause);
  state.last_written = params_.clamp(id, value);
  state.wrote = true;
}

void ControlRouter::handle_midi(const DeviceEvent& event, std::int64_t cause, std::int64_t now_ns) {
  const std::span<const std::uint8_t> bytes{event.bytes.data(), event.byte_count};
  const auto message = decoder_for(event.device.view()).decode(bytes);
  if (!message) {  // malformed: bad; aftertouch, sysex, active sensing: not ours, not bad
    if (const std::string_view problem = midi_problem(bytes); !problem.empty()) bad(problem.data(), event.device.view());
    return;
  }
  const MidiMessage& m = *message;
  switch (m.type) {
    case MidiType::clock: tempo_.midi_clock(now_ns); return;
    case MidiType::start: tempo_.midi_start(now_ns); return;
    case MidiType::continue_: tempo_.midi_continue(now_ns); return;
    case MidiType::stop: tempo_.midi_stop(); return;
    default: break;
  }

  if (learning_ && (m.type == MidiType::control_change || m.type == MidiType::note_on ||
                    m.type == MidiType::pitch_bend)) {
    Binding b;
    b.device = DeviceKind::midi;
    b.midi = m.type;
    b.channel = m.channel;
    b.number = m.type == MidiType::pitch_bend ? -1 : m.number;
    b.param = params_.spec(*learning_).name;
    // Replace any binding of the same control.
    for (std::size_t i = bindings_.list.size(); i-- > 0;) {
      const Binding& old = bindings_.list[i];
      if (!old.audio && old.device == DeviceKind::midi && old.midi == b.midi && old.channel == b.channel && old.number == b.number)
        bindings_.list.erase(bindings_.list.begin() + static_cast<std::ptrdiff_t>(i));
    }
    bindings_.list.push_back(b);
    set_bindings(Bindings(bindings_));
    states_.back().picked_up = true;  // the hand is on it now
    monitor("learn: %s ch%d %d -> %s", m.type == MidiType::control_change ? "cc" : "note", m.channel + 1, m.number,
            b.param.c_str());
    learned_ = b;
    learning_.reset();
  }

  bool bound = false;
  for (std::size_t i = 0; i < bindings_.list.size(); ++i) {
    const Binding& b = bindings_.list[i];
    if (!b.matches(m, event.device.view())) continue;
    bound = true;
    double position = m.value;
    if (b.midi == MidiType::control_change && b.bits == 14) position = m.pair_value;
    if (m.type == MidiType::note_off) position = 0.0;
    // A pad or key bound to a parameter: note on sets it from velocity, note off only releases a boolean.
    if (b.action == ActionKind::none && b.midi == MidiType::note_on && m.type == MidiType::note_off &&
        params_.spec(states_[i].id).type != live::ParamType::boolean)
      continue;
    drive(i, position, is_continuous(b), cause);
  }
  if (m.type == MidiType::control_change)
    monitor("midi %s: cc %d ch%d = %d%s", event.device.c_str(), m.number, m.channel + 1,
            static_cast<int>(std::lround(m.value * 127)), bound ? "" : " (unbound)");
  else if (m.type == MidiType::note_on || m.type == MidiType::note_off)
    monitor("midi %s: note %s %d ch%d vel %d%s", event.device.c_str(), m.type == MidiType::note_on ? "on" : "off",
            m.number, m.channel + 1, static_cast<int>(std::lround(m.value * 127)), bound ? "" : " (unbound)");
  else if (m.type == MidiType::pitch_bend)
    monitor("midi %s: pitch bend ch%d = %.3f%s", event.device.c_str(), m.channel + 1, m.value,
            bound ? "" : " (unbound)");
  else if (m.type == MidiType::program_change)
    monitor("midi %s: program %d ch%d%s", event.device.c_str(), m.number, m.channel + 1, bound ? "" : " (unbound)");
}

void ControlRouter::handle_osc(const DeviceEvent& event, std::int64_t cause) {
  std::string_view address = event.address.view();
  constexpr std::string_view kPrefix = "/cubism/";
  if (address.substr(0, kPrefix.size()) != kPrefix) return bad("unknown address", address);
  std::string_view rest = address.substr(kPrefix.size());
  auto number_argument = [&](double& out) {
    if (event.argument_count < 1 || event.arguments[0].type == 's' || event.arguments[0].type == '?') return false;
    out = event.arguments[0].number;
    return std::isfinite(out);
  };
  auto text_argument = [&](std::string_view& out) {
    if (event.argument_count < 1 || event.arguments[0].type != 's') return false;
    out = event.arguments[0].text.view();
    return true;
  };

  if (rest == "tap") {
    act(ActionKind::tap, -1.0, "", cause);
    monitor("osc: %s", event.address.c_str());
    return;
  }
  if (rest == "reseed" || rest == "b/reseed") {  // the active style's seed one on (layer b's: target "b")
    act(ActionKind::reseed, -1.0, rest == "reseed" ? "" : "b", cause);
    monitor("osc: %s", event.address.c_str());
    return;
  }
  if (rest == "play" || rest == "pause" || rest == "restart") {  // the clip's transport
    act(rest == "play" ? ActionKind::play : rest == "pause" ? ActionKind::pause : ActionKind::restart, -1.0, "", cause);
    monitor("osc: %s", event.address.c_str());
    return;
  }
  if (rest == "cue_point" || rest == "jump") {
    double cue = 0.0;
    if (!number_argument(cue) || !(cue >= 0.0 && cue <= 7.0))
      return bad(rest == "jump" ? "expected /cubism/jump i (a cue point 0 .. 7)" : "expected /cubism/cue_point i (0 .. 7)",
                 address);
    act(rest == "jump" ? ActionKind::jump : ActionKind::cue_point, std::floor(cue), "", cause);
    monitor("osc: %s %d", event.address.c_str(), static_cast<int>(cue));
    return;
  }
  if (rest == "freeze") {
    double on = 0.0;
    if (!number_argument(on)) return bad("expected /cubism/freeze i", address);
    act(ActionKind::freeze, on != 0.0 ? 1.0 : 0.0, "", cause);
    monitor("osc: %s %d", event.address.c_str(), on != 0.0);
    return;
  }
  if (rest == "b/style") {  // layer b's style: the action's target is "b.NAME"
    std::string_view name;
    if (!text_argument(name)) return bad("expected /cubism/b/style s", address);
    char target[64] = "b.";
    const std::size_t length = std::min(name.size(), sizeof target - 3);
    std::copy_n(name.data(), length, target + 2);
    act(ActionKind::style, -1.0, std::string_view(target, length + 2), cause);
    monitor("osc: %s %.*s", event.address.c_str(), static_cast<int>(name.size()), name.data());
    return;
  }
  // [b/]input and cue, N (a number) or NAME: the target "[b.]N" or "[b.]NAME", resolved by the input bank.
  if (rest == "input" || rest == "b/input" || rest == "cue") {
    char target[64];
    int length = 0;
    const char* layer = rest == "b/input" ? "b." : "";
    std::string_view name;
    double number = 0.0;
    if (text_argument(name))
      length = std::snprintf(target, sizeof target, "%s%.*s", layer, static_cast<int>(std::min<std::size_t>(name.size(), 60)),
                             name.data());
    else if (number_argument(number) && number >= 0.0 && number <= 999.0)
      length = std::snprintf(target, sizeof target, "%s%d", layer, static_cast<int>(number));
    else
      return bad(rest == "cue" ? "expected /cubism/cue i|s (0 .. 999 or a name)"
                               : "expected /cubism/[b/]input i|s (0 .. 999 or a name)", address);
    act(rest == "cue" ? ActionKind::cue : ActionKind::input, -1.0,
        std::string_view(target, static_cast<std::size_t>(std::clamp(length, 0, 63))), cause);
    monitor("osc: %s %s", event.address.c_str(), target);
    return;
  }
  if (rest == "style" || rest == "preset") {
    std::string_view name;
    if (!text_argument(name)) return bad(rest == "style" ? "expected /cubism/style s" : "expected /cubism/preset s", address);
    act(rest == "style" ? ActionKind::style : ActionKind::preset, -1.0, name, cause);
    monitor("osc: %s %.*s", event.address.c_str(), static_cast<int>(name.size()), name.data());
    return;
  }

  // [b/]<style>/<param>[/raw]  ->  [b.]<style>.<param>, the value normalised or raw.
  char name[128];
  std::size_t length = 0;
  if (rest.substr(0, 2) == "b/") {
    name[length++] = 'b';
    name[length++] = '.';
    rest.remove_prefix(2);
  }
  bool raw = false;
  if (rest.size() > 4 && rest.substr(rest.size() - 4) == "/raw") {
    raw = true;
    rest.remove_suffix(4);
  }
  const std::size_t slash = rest.find('/');
  if (slash == std::string_view::npos || slash == 0 || slash + 1 >= rest.size() ||
      rest.find('/', slash + 1) != std::string_view::npos || length + rest.size() >= sizeof name)
    return bad("unknown address", address);
  for (std::size_t i = 0; i < rest.size(); ++i) name[length++] = i == slash ? '.' : rest[i];
  const auto id = params_.find(std::string_view(name, length));
  if (!id) return bad("unknown parameter", address);
  double value = 0.0;
  if (!number_argument(value)) return bad("expected a number", address);
  const double target = raw ? value : params_.from_control(*id, value);
  change(*id, target, cause);
  monitor("osc: %s %g -> %.*s = %g", event.address.c_str(), value, static_cast<int>(length), name,
          params_.clamp(*id, target));
}

void ControlRouter::handle_hid(const DeviceEvent& event, std::int64_t cause) {
  bool bound = false;
  for (std::size_t i = 0; i < bindings_.list.size(); ++i) {
    const Binding& b = bindings_.list[i];
    if (b.device != DeviceKind::hid) continue;
    // "vvvv:pppp" matches any serial; "vvvv:pppp:serial" only that one.
    const std::string_view device = event.device.view();
    if (b.hid_device.size() <= 9 ? device.substr(0, 9) != b.hid_device : device != b.hid_device) continue;
    double position = 0.0;
    if (!read_hid_field(b.field, b.dead_zone, event.bytes.data(), event.byte_count, position)) {
      bad("report too short for its binding", device);
      continue;
    }
    bound = true;
    drive(i, position, is_continuous(b), cause);
  }
  if (!bound) monitor("hid %s: %d-byte report (unbound)", event.device.c_str(), event.byte_count);
}

}  // namespace cubism::controllers
