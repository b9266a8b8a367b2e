#include "app/controls.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "controllers/hid_input.hpp"
#include "controllers/midi_input.hpp"
#include "live/log.hpp"

namespace cubism::app {

namespace {
constexpr std::size_t kLatencyWindow = 8192;
constexpr std::size_t kLatencyPerFrame = 256;
}  // namespace

Controls::Controls(live::ParamSet& params, std::size_t inbox_capacity)
    : params_(params), inbox_(inbox_capacity), router_(params) {
  drained_.reserve(inbox_.capacity());
  applied_.reserve(params.size());
  actions_.reserve(64);
  arrivals_.reserve(kLatencyPerFrame);
  latency_ms_.assign(kLatencyWindow, 0.0);
}

Controls::~Controls() { finish(); }

std::string Controls::load_bindings(const std::filesystem::path& path, bool watch) {
  controllers::Bindings bindings;
  if (std::string error = controllers::load_bindings(path, bindings); !error.empty()) return error;
  if (std::string error = router_.set_bindings(bindings); !error.empty()) return path.string() + ": " + error;
  bindings_path_ = path;
  watch_bindings_ = watch;
  std::error_code ec;
  bindings_stamp_ = std::filesystem::last_write_time(path, ec);
  live::log_info("bindings: " + path.string() + " (" + std::to_string(bindings.list.size()) + ")");
  return "";
}

std::string Controls::start_osc(const std::string& bind, int port) {
  osc_ = std::make_unique<controllers::OscServer>(inbox_);
  if (std::string error = osc_->start(bind, port); !error.empty()) {
    osc_.reset();
    return error;
  }
  live::log_info("OSC: listening on " + bind + ":" + std::to_string(osc_->port()));
  return "";
}

std::string Controls::start_midi(const std::string& api, const std::string& port_name, const std::string& connect) {
  if (api != "auto" && api != "alsa" && api != "jack") return "--midi-api " + api + ": expected auto, alsa or jack";
  std::string errors;
  for (const controllers::MidiApi choice : {controllers::MidiApi::alsa, controllers::MidiApi::jack}) {
    const bool is_alsa = choice == controllers::MidiApi::alsa;
    if (api != "auto" && api != (is_alsa ? "alsa" : "jack")) continue;
    midi_ = std::make_unique<controllers::MidiInput>(inbox_);
    std::string error = midi_->start(choice, port_name, connect);
    if (error.empty()) {
      live::log_info("MIDI: virtual port " + port_name + (is_alsa ? " (ALSA sequencer)" : " (JACK)"));
      return "";
    }
    midi_.reset();
    errors += (errors.empty() ? "" : "; ") + error;
  }
  return errors;
}

void Controls::start_hid() {
  hid_backend_ = std::make_unique<controllers::HidapiBackend>();
  restart_hid();
}

void Controls::restart_hid() {
  if (!hid_backend_) return;
  std::vector<std::string> selectors = controllers::hid_selectors(router_.bindings());
  if (hid_ && selectors == hid_selectors_) return;
  hid_.reset();  // joins its thread, closes its devices
  hid_selectors_ = std::move(selectors);
  if (!hid_selectors_.empty()) hid_ = std::make_unique<controllers::HidInput>(*hid_backend_, inbox_, hid_selectors_);
}

std::string Controls::record(const std::filesystem::path& path) { return log_.open(path); }

std::string Controls::open_presets(const std::filesystem::path& folder, const std::string& style) {
  style_ = style;
  return presets_.open(folder, style, params_);
}

void Controls::set_style(const std::string& style) {
  if (style == style_) return;
  if (std::string error = open_presets(presets_.folder(), style); !error.empty()) live::log_error(error);
}

void Controls::style_switched(double t, const std::string& style, std::int64_t cause) {
  controllers::Action action;
  action.kind = controllers::ActionKind::style;
  action.target.assign(style);
  action.cause = cause;
  log_.action(t, action);
  set_style(style);
}

std::string Controls::recall_preset(std::string_view name, double fade_seconds, std::int64_t now_ns, std::int64_t cause) {
  const controllers::Preset* preset = presets_.find(name);
  if (!preset) {
    // Keys and pads may name a preset by its place in the list: "#1" is the first.
    if (name.size() > 1 && name[0] == '#' && name.find_first_not_of("0123456789", 1) == std::string_view::npos &&
        name.size() < 6)
      preset = presets_.at(static_cast<std::size_t>(std::stoi(std::string(name.substr(1)))) - 1);
  }
  if (!preset) {
    preset_message_ = "no preset \"" + std::string(name) + "\" for " + style_ + " in " + presets_.folder().string();
    return preset_message_;
  }
  const double seconds = fade_seconds >= 0.0 ? fade_seconds : preset->fade_seconds;
  for (const auto& [id, value] : preset->values) router_.fade_to(id, value, seconds, now_ns, cause);
  char text[128];
  std::snprintf(text, sizeof text, "preset %s (%.1f s)", preset->name.c_str(), seconds);
  preset_message_ = text;
  live::log_info(preset_message_);
  return "";
}

std::string Controls::save_preset(const std::string& name) {
  if (std::string error = presets_.save(name, params_, 0.0); !error.empty()) {
    preset_message_ = error;
    return error;
  }
  preset_message_ = "saved preset " + name + " in " + presets_.folder().string();
  live::log_info(preset_message_);
  return "";
}

std::string Controls::add_lfo(std::string_view text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string_view::npos) return "--lfo " + std::string(text) + ": expected NAME=SHAPE[:DEPTH[:DIVISION]]";
  const std::string name(text.substr(0, eq));
  const std::optional<live::ParamId> id = params_.find(name);
  if (!id) return "--lfo: unknown parameter \"" + name + "\" (cubism styles lists them)";
  std::vector<std::string> fields;
  std::string rest(text.substr(eq + 1));
  for (std::size_t start = 0;;) {
    const std::size_t colon = rest.find(':', start);
    fields.push_back(rest.substr(start, colon == std::string::npos ? std::string::npos : colon - start));
    if (colon == std::string::npos) break;
    start = colon + 1;
  }
  controllers::Lfo lfo;
  if (fields[0] == "sine") lfo.shape = controllers::LfoShape::sine;
  else if (fields[0] == "triangle") lfo.shape = controllers::LfoShape::triangle;
  else if (fields[0] == "square") lfo.shape = controllers::LfoShape::square;
  else if (fields[0] == "saw") lfo.shape = controllers::LfoShape::saw;
  else return "--lfo " + std::string(text) + ": unknown shape \"" + fields[0] + "\" (sine, triangle, square, saw)";
  auto number = [](const std::string& field, double& out) {
    char* end = nullptr;
    out = std::strtod(field.c_str(), &end);
    return !field.empty() && end && *end == '\0';
  };
  if (fields.size() > 1 && (!number(fields[1], lfo.depth) || lfo.depth < 0.0 || lfo.depth > 1.0))
    return "--lfo " + std::string(text) + ": depth must be 0..1 (of the range, either side)";
  if (fields.size() > 2 && (!number(fields[2], lfo.division) || lfo.division <= 0.0 || lfo.division > 64.0))
    return "--lfo " + std::string(text) + ": division must be beats per cycle, above 0 and at most 64";
  if (fields.size() > 3) return "--lfo " + std::string(text) + ": expected NAME=SHAPE[:DEPTH[:DIVISION]]";
  router_.set_lfo(*id, lfo);
  return "";
}

std::string Controls::replay(const std::filesystem::path& path) {
  std::vector<controllers::LoggedEvent> events;
  if (std::string error = controllers::read_control_log(path, params_, events); !error.empty()) return error;
  replay_ = std::make_unique<controllers::ControlReplay>(std::move(events));
  return "";
}

FrameActions Controls::before_slice(double t, std::int64_t now_ns) {
  last_t_ = t;
  arrivals_.clear();
  if (replay_) {
    // Render: the log's clock is t itself; its events arrive at now_ns, the render clock's time of t.
    replay_->feed_until(t, now_ns, router_);
  }
  inbox_.drain(drained_);
  for (const controllers::DeviceEvent& event : drained_) {
    const std::int64_t line = log_.device(t, event);
    router_.handle(event, line, event.arrival_ns ? event.arrival_ns : now_ns);
    if (event.arrival_ns && arrivals_.size() < kLatencyPerFrame) arrivals_.push_back(event.arrival_ns);
  }
  router_.apply(now_ns, applied_, actions_);
  for (const controllers::AppliedChange& change : applied_)
    log_.param(t, params_.spec(change.id), change.value, change.cause);

  FrameActions out;
  bool recalled = false;
  for (const controllers::Action& action : actions_) {
    // A style switch is logged when it shows (style_switched), not when asked for.
    const std::int64_t line = action.kind == controllers::ActionKind::style ? -1 : log_.action(t, action);
    switch (action.kind) {
      case controllers::ActionKind::freeze:
        if (action.value < 0) out.toggle_freeze = !out.toggle_freeze;
        else out.freeze = action.value > 0, out.toggle_freeze = false;
        break;
      case controllers::ActionKind::tap: router_.tempo().tap(now_ns); break;
      case controllers::ActionKind::style:
        out.switch_style = true;
        out.style = action.target;
        out.style_cause = action.cause;
        break;
      case controllers::ActionKind::preset:
        if (std::string error = recall_preset(action.target.view(), action.value, now_ns, line); !error.empty())
          live::log_warning(error);
        else recalled = true;
        break;
      case controllers::ActionKind::none: break;
    }
  }
  if (recalled) {  // a preset's first step (all of it, without a fade) shows in this very frame
    router_.apply(now_ns, applied_, actions_);
    for (const controllers::AppliedChange& change : applied_)
      log_.param(t, params_.spec(change.id), change.value, change.cause);
  }
  return out;
}

std::optional<double> Controls::replay_frame_time(std::int64_t k) const {
  if (!replay_ || k < 0 || static_cast<std::size_t>(k) >= replay_->frame_times().size()) return std::nullopt;
  return replay_->frame_times()[static_cast<std::size_t>(k)];
}

void Controls::presented(double t, std::int64_t now_ns) {
  log_.frame(t);
  for (const std::int64_t arrival : arrivals_) {
    latency_ms_[latency_count_ % kLatencyWindow] = static_cast<double>(now_ns - arrival) / 1e6;
    ++latency_count_;
  }
  arrivals_.clear();
}

void Controls::poll_files(double t) {
  if (watch_bindings_) {
    std::error_code ec;
    const auto stamp = std::filesystem::last_write_time(bindings_path_, ec);
    if (!ec && stamp != bindings_stamp_) {
      bindings_stamp_ = stamp;
      controllers::Bindings bindings;
      std::string error = controllers::load_bindings(bindings_path_, bindings);
      if (error.empty()) error = router_.set_bindings(bindings);
      if (!error.empty()) {
        if (error != last_bindings_error_) live::log_error(error + " (the last good bindings stay in force)");
        last_bindings_error_ = error;
      } else {
        last_bindings_error_.clear();
        restart_hid();
        live::log_info("bindings reloaded: " + bindings_path_.string());
        log_.bindings(t, "reload", bindings_path_.string());
      }
    }
  }
  // Presets edited or added on disk (a malformed one is said once; its last good version stays).
  if (!presets_.folder().empty())
    if (std::string error = presets_.reload(params_); !error.empty()) live::log_error(error);
  controllers::Binding learned;
  if (router_.take_learned(learned)) {
    log_.bindings(t, "learned", learned.param);
    if (!bindings_path_.empty()) {
      if (std::string error = controllers::save_bindings(bindings_path_, router_.bindings()); !error.empty())
        live::log_error(error);
      std::error_code ec;
      bindings_stamp_ = std::filesystem::last_write_time(bindings_path_, ec);
    }
  }
  log_.flush();
}

Controls::Latency Controls::latency() const {
  Latency l;
  l.samples = std::min(latency_count_, kLatencyWindow);
  if (l.samples == 0) return l;
  std::vector<double> sorted(latency_ms_.begin(), latency_ms_.begin() + static_cast<std::ptrdiff_t>(l.samples));
  std::sort(sorted.begin(), sorted.end());
  l.median_ms = sorted[sorted.size() / 2];
  l.p95_ms = sorted[std::min(sorted.size() - 1, sorted.size() * 95 / 100)];
  return l;
}

void Controls::finish() {
  if (osc_) osc_->stop();
  if (midi_) midi_->stop();
  hid_.reset();
  log_.flush();
  log_.close();
}

}  // namespace cubism::app
