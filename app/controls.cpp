#include "app/controls.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <mutex>
#include <thread>
#include <tuple>
#include <utility>

#include "capture/built_without.hpp"
#include "controllers/hid_input.hpp"
#include "controllers/link_tempo.hpp"
#include "controllers/midi_input.hpp"
#include "live/echo.hpp"
#include "live/engine.hpp"
#include "live/log.hpp"
#include "live/style.hpp"

namespace cubism::app {

namespace {
constexpr std::size_t kLatencyWindow = 8192;
constexpr std::size_t kLatencyPerFrame = 256;
constexpr auto kLookPeriod = std::chrono::milliseconds(250);
// live's --osc-port when none is given (app/main.cpp): in a build without OSC that port means "OSC if there is
// any", so the show starts without it after one warning; any other port asked for is said as an error.
constexpr int kDefaultOscPort = 9000;
}  // namespace

// The watcher of a live run's files, on its own thread: every kLookPeriod it
// looks at the bindings file and the presets folder, and reads and parses
// what changed (a malformed file is said here, once). What it made waits in
// a mailbox until the frame loop's next poll_files() takes it, moving
// pointers, allocating nothing; what that replaced comes back to be
// destroyed here, not on the frame loop. The frame loop seeds it with what is
// in force (at the start, and whenever the frame loop itself changed it), so
// the watcher reports only what changed on disk since.
class Controls::FileWatch {
 public:
  explicit FileWatch(const live::ParamSet& params) : params_(params) {}
  ~FileWatch() { stop(); }
  FileWatch(const FileWatch&) = delete;
  FileWatch& operator=(const FileWatch&) = delete;

  void start() { thread_ = std::thread([this] { run(); }); }
  void stop() {
    {
      std::lock_guard lock(mutex_);
      quit_ = true;
    }
    wake_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  // Frame loop: the presets in force (a copy) and their generation; newer than any copy made before.
  void seed_presets(std::unique_ptr<PresetShelf> copy, std::uint64_t generation) {
    std::lock_guard lock(mutex_);
    presets_seed_ = std::move(copy);
    seed_generation_ = generation;
  }
  // Frame loop: the bindings file to watch and the modification time of the version in force.
  void seed_bindings(const std::filesystem::path& path, std::filesystem::file_time_type stamp) {
    std::lock_guard lock(mutex_);
    bindings_seed_ = {path, stamp};
    bindings_seeded_ = true;
  }

  // Frame loop: what was made since the last call (either pointer may be
  // null), and the generation of the presets it was made from. False, at the
  // cost of one atomic load, when nothing was.
  bool take(std::unique_ptr<PresetShelf>& presets, std::uint64_t& generation,
            std::unique_ptr<controllers::Bindings>& bindings) {
    if (!ready_.load(std::memory_order_acquire)) return false;
    std::lock_guard lock(mutex_);
    ready_.store(false, std::memory_order_relaxed);
    presets = std::move(presets_made_);
    generation = made_generation_;
    bindings = std::move(bindings_made_);
    return true;
  }
  // Frame loop: what take() handed over or replaced, to be destroyed on the
  // watcher's thread. The slots are empty here: the watcher empties them each
  // time it hands something over, and each take() follows one handing over.
  void retire(std::unique_ptr<PresetShelf> presets, std::unique_ptr<controllers::Bindings> bindings) {
    std::lock_guard lock(mutex_);
    if (presets) presets_retired_ = std::move(presets);
    if (bindings) bindings_retired_ = std::move(bindings);
  }
  std::uint64_t looks() const { return looks_.load(std::memory_order_acquire); }

 private:
  void run() {
    std::unique_lock lock(mutex_);
    while (!quit_) {
      std::unique_ptr<PresetShelf> seed = std::move(presets_seed_);
      const std::uint64_t seed_generation = seed_generation_;
      const bool bindings_seeded = std::exchange(bindings_seeded_, false);
      if (bindings_seeded) std::tie(bindings_path_, bindings_stamp_) = bindings_seed_;
      lock.unlock();
      if (seed) {
        presets_ = std::move(*seed);
        generation_ = seed_generation;
        watching_presets_ = true;
      }
      if (bindings_seeded) bindings_error_.clear();
      std::unique_ptr<PresetShelf> presets;
      std::unique_ptr<controllers::Bindings> bindings;
      look(presets, bindings);
      lock.lock();
      // Destroyed here, after the lock: what the frame loop gave back, and a copy it never took.
      std::unique_ptr<PresetShelf> dead_presets[2] = {std::move(presets_retired_), nullptr};
      std::unique_ptr<controllers::Bindings> dead_bindings[2] = {std::move(bindings_retired_), nullptr};
      if (presets) {
        dead_presets[1] = std::move(presets_made_);  // only the newest counts
        presets_made_ = std::move(presets);
        made_generation_ = generation_;
      }
      if (bindings) {
        dead_bindings[1] = std::move(bindings_made_);
        bindings_made_ = std::move(bindings);
      }
      if (presets_made_ || bindings_made_) ready_.store(true, std::memory_order_release);
      looks_.fetch_add(1, std::memory_order_release);
      lock.unlock();
      for (auto& dead : dead_presets) dead.reset();
      for (auto& dead : dead_bindings) dead.reset();
      lock.lock();
      wake_.wait_for(lock, kLookPeriod, [&] { return quit_; });
    }
  }

  void look(std::unique_ptr<PresetShelf>& presets, std::unique_ptr<controllers::Bindings>& bindings) {
    if (!bindings_path_.empty()) {
      std::error_code ec;
      const auto stamp = std::filesystem::last_write_time(bindings_path_, ec);
      if (!ec && stamp != bindings_stamp_) {
        bindings_stamp_ = stamp;
        auto parsed = std::make_unique<controllers::Bindings>();
        if (std::string error = controllers::load_bindings(bindings_path_, *parsed); !error.empty()) {
          if (error != bindings_error_) live::log_error(error + " (the last good bindings stay in force)");
          bindings_error_ = error;
        } else {
          bindings_error_.clear();
          bindings = std::move(parsed);
        }
      }
    }
    // Presets edited or added on disk (a malformed one is said once; its last good version stays).
    if (!watching_presets_ || presets_.empty() || presets_.front().folders().empty()) return;
    bool changed = false;
    // Every style's, so that a style switch finds them read. (Their malformed
    // files were said when the first library read them.)
    for (const live::StyleEntry& entry : live::style_catalog()) {
      if (std::any_of(presets_.begin(), presets_.end(), [&](const auto& l) { return l.style() == entry.name; }))
        continue;
      controllers::PresetLibrary library;
      library.open(presets_.front().folders(), std::string(entry.name), params_);
      presets_.push_back(std::move(library));
      changed = true;
    }
    // Each library reads every file: a malformed one is said once (by its
    // style's library when it was good before: "the last good version stays").
    std::vector<std::string> lines;
    for (controllers::PresetLibrary& library : presets_) {
      const std::uint64_t before = library.version();
      const std::string errors = library.reload(params_);
      for (std::size_t start = 0; start < errors.size();) {
        const std::size_t end = std::min(errors.find('\n', start), errors.size());
        lines.push_back(errors.substr(start, end - start));
        start = end + 1;
      }
      changed = changed || library.version() != before;
    }
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const bool repeated = std::find(lines.begin(), lines.begin() + static_cast<std::ptrdiff_t>(i), lines[i]) !=
                            lines.begin() + static_cast<std::ptrdiff_t>(i);
      const bool kept_elsewhere = std::any_of(lines.begin(), lines.end(), [&](const std::string& other) {
        return other.size() > lines[i].size() && other.rfind(lines[i] + " (", 0) == 0;
      });
      if (!repeated && !kept_elsewhere) live::log_error(lines[i]);
    }
    if (changed) presets = std::make_unique<PresetShelf>(presets_);
  }

  const live::ParamSet& params_;  // its declarations only (PresetLibrary::reload)
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::atomic<bool> ready_{false};  // something waits in presets_made_ or bindings_made_
  std::atomic<std::uint64_t> looks_{0};

  // Under mutex_. From the frame loop:
  bool quit_ = false;
  std::unique_ptr<PresetShelf> presets_seed_;
  std::uint64_t seed_generation_ = 0;
  std::pair<std::filesystem::path, std::filesystem::file_time_type> bindings_seed_;
  bool bindings_seeded_ = false;
  // To the frame loop:
  std::unique_ptr<PresetShelf> presets_made_;
  std::uint64_t made_generation_ = 0;
  std::unique_ptr<controllers::Bindings> bindings_made_;
  // Back from it:
  std::unique_ptr<PresetShelf> presets_retired_;
  std::unique_ptr<controllers::Bindings> bindings_retired_;

  // The watcher thread's own.
  PresetShelf presets_;
  std::uint64_t generation_ = 0;
  bool watching_presets_ = false;
  std::filesystem::path bindings_path_;
  std::filesystem::file_time_type bindings_stamp_{};
  std::string bindings_error_;
};

Controls::Controls(live::ParamSet& params, std::size_t inbox_capacity)
    : params_(params), inbox_(inbox_capacity), router_(params),
      shelf_(std::make_unique<PresetShelf>(1)), presets_(&shelf_->front()) {
  drained_.reserve(inbox_.capacity());
  applied_.reserve(params.size());
  actions_.reserve(64);
  style_requests_.reserve(8);  // live: one (every input's); a bank's replay: one an input
  deferred_.reserve(16);
  arrivals_.reserve(kLatencyPerFrame);
  latency_ms_.assign(kLatencyWindow, 0.0);
  feedback_sent_.assign(params.size(), std::numeric_limits<double>::quiet_NaN());
  feedback_changes_.reserve(params.size());
}

Controls::~Controls() { finish(); }

std::string Controls::load_bindings(const std::filesystem::path& path, bool watch) {
  controllers::Bindings bindings;
  if (std::string error = controllers::load_bindings(path, bindings); !error.empty()) return error;
  if (std::string error = router_.set_bindings(bindings); !error.empty()) return path.string() + ": " + error;
  bindings_changed();
  bindings_path_ = path;
  watch_bindings_ = watch;
  std::error_code ec;
  bindings_stamp_ = std::filesystem::last_write_time(path, ec);
  if (watch_ && watch) watch_->seed_bindings(path, bindings_stamp_);
  live::log_info("bindings: " + path.string() + " (" + std::to_string(bindings.list.size()) + ")");
  return "";
}

std::string Controls::start_osc(const std::string& bind, int port) {
  if (!controllers::osc_built_in()) {
    const std::string why = capture::built_without("liblo", "CUBISM_WITH_OSC");
    if (port != kDefaultOscPort) return "--osc-port " + std::to_string(port) + ": " + why;
    live::log_warning("OSC: off (" + why + ")");
    return "";
  }
  osc_ = std::make_unique<controllers::OscServer>(inbox_);
  osc_->set_feedback(&feedback_sender());
  if (std::string error = osc_->start(bind, port); !error.empty()) {
    osc_.reset();
    return error;
  }
  osc_bind_ = bind;
  live::log_info("OSC: listening on " + bind + ":" + std::to_string(osc_->port()));
  return "";
}

controllers::OscFeedback& Controls::feedback_sender() {
  if (!osc_feedback_) {
    osc_feedback_ = std::make_unique<controllers::OscFeedback>(params_);
    osc_feedback_->start();
  }
  return *osc_feedback_;
}

std::string Controls::add_osc_feedback(const std::string& target) {
  std::string host;
  int port = 0;
  if (std::string error = controllers::parse_osc_target(target, host, port); !error.empty()) return error;
  if (!controllers::osc_built_in())
    return "--osc-feedback " + target + ": " + capture::built_without("liblo", "CUBISM_WITH_OSC");
  return feedback_sender().subscribe(host, port);
}

namespace {
// The cause a forwarded event's changes carry when no control log numbers its line:
// no log line, no audio source (controllers/audio_source.hpp), written as no cause.
constexpr std::int64_t kForwardedCause = std::numeric_limits<std::int64_t>::min() / 2;
}  // namespace

std::string Controls::add_osc_forward(const std::string& target, std::string_view option) {
  std::string host;
  int port = 0;
  if (std::string error = controllers::parse_osc_target(target, host, port, option); !error.empty()) return error;
  if (!controllers::osc_built_in())
    return std::string(option) + " " + target + ": " + capture::built_without("liblo", "CUBISM_WITH_OSC");
  if (!forward_) {
    forward_ = std::make_unique<controllers::OscForward>();
    forward_known_.assign(params_.size(), std::numeric_limits<double>::quiet_NaN());
    forwarded_lines_.reserve(inbox_.capacity());
    for (const live::ParamSpec& spec : params_.specs()) {
      const std::string address = controllers::osc_address_of(spec.name);  // "/cubism/..."
      forward_addresses_.push_back(std::string(controllers::kForwardedPrefix) + address.substr(8) + "/raw");
    }
  }
  return forward_->add_peer(host, port);  // its thread starts at the first frame, every peer named
}

bool Controls::forwarded_cause(std::int64_t cause) const {
  if (cause == kForwardedCause) return true;
  if (cause < 0) return false;
  return std::find(forwarded_lines_.begin(), forwarded_lines_.end(), cause) != forwarded_lines_.end();
}

void Controls::note_forwarded_changes() {
  if (!forward_) return;
  for (const controllers::AppliedChange& change : applied_)
    if (forwarded_cause(change.cause)) forward_known_[static_cast<std::size_t>(change.id)] = params_.value(change.id);
}

void Controls::forward(std::string_view rest, char type, double number, std::string_view text) {
  controllers::ForwardMessage& m = forward_message_;
  char address[128];
  std::snprintf(address, sizeof address, "%.*s%.*s", static_cast<int>(controllers::kForwardedPrefix.size()),
                controllers::kForwardedPrefix.data(), static_cast<int>(rest.size()), rest.data());
  m.address.assign(address);
  m.type = type;
  m.number = number;
  m.text.assign(text);
  forward_->queue(m);
}

namespace {
// The style after `style` in the catalog (what an empty style target, key N's, asks for); empty if unknown.
std::string_view next_style_after(std::string_view style) {
  const auto& catalog = live::style_catalog();
  for (std::size_t i = 0; i < catalog.size(); ++i)
    if (catalog[i].name == style) return catalog[(i + 1) % catalog.size()].name;
  return {};
}
}  // namespace

void Controls::forward_actions() {
  if (!forward_) return;
  using controllers::ActionKind;
  for (const controllers::Action& action : actions_) {
    if (forwarded_cause(action.cause)) continue;
    const std::string_view target = action.target.view();
    const bool layer_b = target.substr(0, 2) == "b.";
    switch (action.kind) {
      case ActionKind::tap: forward("tap", 'N'); break;
      case ActionKind::restart: forward("restart", 'N'); break;
      case ActionKind::style: {
        // "The next style" (key N, --cycle-styles) goes as the style it is
        // here: a peer asked again while it already shows that style stays.
        std::string_view name = layer_b ? target.substr(2) : target;
        if (name.empty()) name = next_style_after(layer_b ? std::string_view(style_b_) : std::string_view(style_));
        forward(layer_b ? "b/style" : "style", 's', 0.0, name);
        break;
      }
      case ActionKind::input: forward(layer_b ? "b/input" : "input", 's', 0.0, layer_b ? target.substr(2) : target); break;
      case ActionKind::cue: forward("cue", 's', 0.0, target); break;
      case ActionKind::freeze:  // a toggle goes as its outcome, once the frame loop decided it (freeze_toggled)
        if (action.value >= 0.0) forward("freeze", 'i', action.value > 0.0 ? 1.0 : 0.0);
        break;
      case ActionKind::cue_point:
      case ActionKind::jump: {
        int cue = action.value >= 0 ? static_cast<int>(action.value) : 0;
        if (action.value < 0 && target.size() == 1) cue = target[0] - '0';
        forward(action.kind == ActionKind::jump ? "jump" : "cue_point", 'i', cue);
        break;
      }
      // Their effects travel as the parameter values they set (forward_changes).
      case ActionKind::preset:
      case ActionKind::reseed:
      case ActionKind::play:
      case ActionKind::pause:
      case ActionKind::none: break;
    }
  }
}

void Controls::freeze_toggled(bool frozen) {
  if (!forward_) return;
  forward("freeze", 'i', frozen ? 1.0 : 0.0);
  forward_->send_queued();
}

void Controls::forward_changes() {
  if (!forward_) return;
  if (!forward_started_) {
    forward_->start();
    forward_started_ = true;
    if (forward_styles_) {  // an installation's scene: its turn begins with its styles
      forward("style", 's', 0.0, style_);
      if (!style_b_.empty()) forward("b/style", 's', 0.0, style_b_);
    }
  }
  controllers::ForwardMessage& m = forward_message_;
  for (std::size_t i = 0; i < forward_known_.size(); ++i) {
    const auto id = static_cast<live::ParamId>(i);
    const double value = params_.value(id);
    if (value == forward_known_[i]) continue;
    const bool first = std::isnan(forward_known_[i]);  // the first frame: each instance starts from its own values
    forward_known_[i] = value;
    if (first) continue;
    // "/cubism/forwarded/" + the parameter's address less "/cubism/", + "/raw".
    m.address.assign(forward_addresses_[i]);
    m.type = 'd';
    m.number = value;
    forward_->queue(m);
  }
  forward_->send_queued();
}

std::string Controls::start_oscquery(int port) {
  if (!osc_) return "OSCQuery: no OSC server to describe (--osc-port -1)";
  oscquery_ = std::make_unique<controllers::OscQueryServer>(params_);
  // A server on 0.0.0.0 is reached at 127.0.0.1 too; the tree says the address it was given otherwise.
  const std::string ip = osc_bind_ == "0.0.0.0" ? "127.0.0.1" : osc_bind_;
  if (std::string error = oscquery_->start(port, ip, osc_->port()); !error.empty()) {
    oscquery_.reset();
    return error;
  }
  live::log_info("OSCQuery: http://127.0.0.1:" + std::to_string(oscquery_->port()) + "/");
  return "";
}

std::string Controls::set_bindings(const controllers::Bindings& bindings) {
  std::string error = router_.set_bindings(bindings);
  bindings_changed();
  return error;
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
      midi_out_ = std::make_unique<controllers::MidiOutput>();
      if (std::string failed = midi_out_->start(choice, port_name + "-out", port_name, connect); !failed.empty()) {
        live::log_warning(failed + " (running without MIDI feedback)");
        midi_out_.reset();
      }
      return "";
    }
    midi_.reset();
    errors += (errors.empty() ? "" : "; ") + error;
  }
  return errors;
}

void Controls::start_link(bool discovery) {
  link_ = std::make_unique<controllers::LinkTempo>(router_.tempo().bpm(), discovery);
  char text[128];
  std::snprintf(text, sizeof text, "Link: %s at %.1f BPM, quantum %.0f beats (a bar)",
                discovery ? "joining the session on the network" : "a session of one, without discovery",
                router_.tempo().bpm(), controllers::LinkTempo::kQuantum);
  live::log_info(text);
}

void Controls::start_hid() {
  hid_backend_ = std::make_unique<controllers::HidapiBackend>();
  restart_hid();
}

void Controls::restart_hid() {
  if (!hid_backend_) return;
  std::vector<std::string> selectors = controllers::hid_selectors(router_.bindings());
  if (!controllers::hidapi_built_in()) {
    // The bindings load; their HID devices are said once (when first named), never opened.
    if (!selectors.empty() && hid_selectors_.empty())
      live::log_warning("HID: not built in (" + capture::built_without("hidapi", "CUBISM_WITH_HID") + "): the " +
                        std::to_string(selectors.size()) + " HID device(s) the bindings name (" + selectors.front() +
                        (selectors.size() > 1 ? ", ..." : "") + ") do nothing");
    hid_selectors_ = std::move(selectors);
    return;
  }
  if (hid_ && selectors == hid_selectors_) return;
  hid_.reset();  // joins its thread, closes its devices
  hid_selectors_ = std::move(selectors);
  if (!hid_selectors_.empty()) hid_ = std::make_unique<controllers::HidInput>(*hid_backend_, inbox_, hid_selectors_);
}

std::string Controls::record(const std::filesystem::path& path) { return log_.open(path); }

controllers::PresetLibrary* Controls::on_shelf(std::string_view style) {
  for (controllers::PresetLibrary& library : *shelf_)
    if (library.style() == style) return &library;
  return nullptr;
}

std::string Controls::open_presets(const std::filesystem::path& folder, const std::string& style) {
  return open_presets(std::vector<std::filesystem::path>{folder}, style);
}

std::string Controls::open_presets(const std::vector<std::filesystem::path>& folders, const std::string& style) {
  style_ = style;
  controllers::PresetLibrary library;
  std::string error = library.open(folders, style, params_);
  if (shelf_->front().folders() != folders) shelf_->clear();  // other folders: the styles read are of no use
  if (controllers::PresetLibrary* known = on_shelf(style)) *known = std::move(library);
  else shelf_->push_back(std::move(library));
  presets_ = on_shelf(style);
  ++presets_generation_;
  if (watch_) watch_->seed_presets(std::make_unique<PresetShelf>(*shelf_), presets_generation_);
  return error;
}

void Controls::set_style(const std::string& style) {
  if (style == style_) return;
  if (controllers::PresetLibrary* library = on_shelf(style)) {  // read already (live: by the watcher)
    style_ = style;
    presets_ = library;
    return;
  }
  const std::vector<std::filesystem::path> folders = presets_->folders();
  if (std::string error = open_presets(folders, style); !error.empty()) live::log_error(error);
}

void Controls::style_switched(double t, const std::string& style, std::int64_t cause, std::int64_t from) {
  log_style_switch(t, style, cause, from);
  set_style(style);
}

void Controls::log_style_switch(double t, std::string_view style, std::int64_t cause, std::size_t input,
                                std::int64_t from) {
  // Input 0's layer b is the performer's, as its layer a is (set_style).
  if (input == 0 && style.substr(0, 2) == "b.") style_b_.assign(style.substr(2));
  controllers::Action action;
  action.kind = controllers::ActionKind::style;
  action.target.assign(style);
  action.cause = cause;
  action.value = static_cast<double>(from);  // < 0: not written
  log_.action(t, action, static_cast<int>(input));
}

void Controls::log_style_switch(double t, std::string_view style, std::int64_t cause, std::int64_t from) {
  if (style.substr(0, 2) == "b.") style_b_.assign(style.substr(2));
  controllers::Action action;
  action.kind = controllers::ActionKind::style;
  action.target.assign(style);
  action.cause = cause;
  action.value = static_cast<double>(from);  // < 0: not written
  log_.action(t, action);
}

std::string Controls::recall_preset(std::string_view name, double fade_seconds, std::int64_t now_ns, std::int64_t cause) {
  const controllers::Preset* preset = presets_->find(name);
  if (!preset) {
    // Keys and pads may name a preset by its place in the list: "#1" is the first.
    if (name.size() > 1 && name[0] == '#' && name.find_first_not_of("0123456789", 1) == std::string_view::npos &&
        name.size() < 6)
      preset = presets_->at(static_cast<std::size_t>(std::stoi(std::string(name.substr(1)))) - 1);
  }
  if (!preset) {
    // A file of that name that does not read is said as its own one line.
    preset_message_ = presets_->problem(name);
    if (preset_message_.empty()) {
      std::string where;
      for (const std::filesystem::path& folder : presets_->folders())
        where += (where.empty() ? "" : " nor ") + folder.string();
      preset_message_ = "no preset \"" + live::shortened(name) + "\" for " + style_ + " in " + where;
    }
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
  if (std::string error = presets_->save(name, params_, 0.0); !error.empty()) {
    preset_message_ = error;
    return error;
  }
  ++presets_generation_;  // a copy the watcher made before the save would lose it
  if (watch_) watch_->seed_presets(std::make_unique<PresetShelf>(*shelf_), presets_generation_);
  preset_message_ = "saved preset " + name + " in " + presets_->folder().string();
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
  if (fields.size() > 1 && (!number(fields[1], lfo.depth) || !(lfo.depth >= 0.0 && lfo.depth <= 1.0)))
    return "--lfo " + std::string(text) + ": depth must be 0..1 (of the range, either side)";
  if (fields.size() > 2 && (!number(fields[2], lfo.division) || !(lfo.division > 0.0 && lfo.division <= 64.0)))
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

bool Controls::reseed(std::string_view target, std::int64_t cause) {
  const bool layer_b = target == "b";
  if (!layer_b && !target.empty() && target != "a") {
    live::log_warning("reseed: target \"" + live::shortened(target) + "\" is neither empty (layer a) nor \"b\"");
    return false;
  }
  const std::string& style = layer_b ? style_b_ : style_;
  if (style.empty()) {
    live::log_warning(layer_b ? "reseed b: there is no layer b (--style-b)" : "reseed: no style is active");
    return false;
  }
  char name[96];
  std::snprintf(name, sizeof name, "%s%s.seed", layer_b ? "b." : "", style.c_str());
  const std::optional<live::ParamId> id = params_.find(name);
  if (!id) {  // timeslice: nothing of it is random
    live::log_info(std::string("reseed: ") + style + " makes no random choices");
    return false;
  }
  // One on, past the last back to 0 (the run's own seed). Two reseeds in one frame step it once.
  const live::ParamSpec& spec = params_.spec(*id);
  const double value = params_.value(*id) + 1.0;
  router_.change(*id, value > spec.max ? spec.min : value, cause);
  return true;
}

void Controls::input_switched(double t, std::size_t index, std::int64_t cause, bool layer_b) {
  controllers::Action action;
  action.kind = controllers::ActionKind::input;
  char target[24];
  std::snprintf(target, sizeof target, "%s%zu", layer_b ? "b." : "", index);
  action.target.assign(target);
  action.cause = cause;
  log_.action(t, action);
}

// The frame's style switches and preset recalls held back to the next beat
// or bar (mix.quantize), and those whose beat has come let through.
void Controls::quantize(std::int64_t now_ns) {
  constexpr std::size_t kMostDeferred = 16;  // more in one beat: the later ones go at once
  constexpr double kBeatsPerBar = 4.0;
  const double beats = router_.tempo().beats_at(now_ns);
  // A stopped tempo (MIDI stop) has no next beat: nothing waits for one.
  const int mode = router_.tempo().running() ? static_cast<int>(params_.value(quantize_id_)) : 0;
  if (mode > 0) {
    const double at_beat = mode == 1 ? std::floor(beats) + 1.0 : (std::floor(beats / kBeatsPerBar) + 1.0) * kBeatsPerBar;
    std::size_t kept = 0;
    for (const controllers::Action& action : actions_) {
      const bool held = (action.kind == controllers::ActionKind::style || action.kind == controllers::ActionKind::preset) &&
                        deferred_.size() < kMostDeferred;
      if (held) deferred_.push_back({action, at_beat});
      else actions_[kept++] = action;
    }
    actions_.resize(kept);
  }
  for (std::size_t i = 0; i < deferred_.size();) {
    // A beat count that went back (Link joining a session renumbers the beats,
    // the phase kept) would hold an action beyond its bar: none waits longer.
    const bool went_back = deferred_[i].at_beat - beats > kBeatsPerBar;
    if (beats >= deferred_[i].at_beat || went_back || mode == 0) {
      actions_.push_back(deferred_[i].action);
      deferred_.erase(deferred_.begin() + static_cast<std::ptrdiff_t>(i));
    } else {
      ++i;
    }
  }
}

FrameActions Controls::before_slice(double t, std::int64_t now_ns) {
  last_t_ = t;
  arrivals_.clear();
  if (replay_) {
    // Render: the log's clock is t itself; its events arrive at now_ns, the render clock's time of t.
    replay_->feed_until(t, now_ns, router_);
  }
  inbox_.drain(drained_);
  forwarded_lines_.clear();
  for (const controllers::DeviceEvent& event : drained_) {
    const std::int64_t line = log_.device(t, event);
    if (midi_out_ && event.kind == controllers::DeviceKind::midi)
      midi_feedback_.heard({event.bytes.data(), event.byte_count});  // what its control shows now
    std::int64_t cause = line;
    if (forward_ && controllers::is_forwarded(event)) {  // what it changes is not forwarded again
      if (line >= 0) forwarded_lines_.push_back(line);
      else cause = kForwardedCause;
    }
    router_.handle(event, cause, event.arrival_ns ? event.arrival_ns : now_ns);
    if (event.arrival_ns && arrivals_.size() < kLatencyPerFrame) arrivals_.push_back(event.arrival_ns);
  }
  // Before the LFOs and the quantising read the beat: the session's, with this frame's MIDI clock in it.
  if (link_) link_->update(router_.tempo(), now_ns);
  // A Link session cannot be had again: its tempo and phase go into the log, once a frame.
  if (router_.tempo().followed())
    log_.tempo(t, router_.tempo().bpm(), router_.tempo().beats_at(now_ns),
               router_.tempo().source() == controllers::Tempo::Source::audio);
  router_.apply(now_ns, applied_, actions_);
  for (const controllers::AppliedChange& change : applied_)
    log_.param(t, params_.spec(change.id), change.value, change.cause);
  note_forwarded_changes();
  forward_actions();  // as asked: a quantised one waits for the beat at each peer too
  if (quantize_id_ >= 0) quantize(now_ns);

  FrameActions out;
  style_requests_.clear();
  bool recalled = false;  // a preset recalled, play / pause or a reseed: applied again at once
  for (const controllers::Action& action : actions_) {
    // A style switch is logged when it shows (style_switched), not when asked for.
    // So is an input switch (the input bank logs it).
    const bool logged_later = action.kind == controllers::ActionKind::style || action.kind == controllers::ActionKind::input;
    // Replaying a recorded show, such a switch comes from the line that logged
    // it showing, never again from the device event that asked: a switch the
    // show gave up (superseded before it was ready) was never seen.
    if (logged_later && replays_frame_times() && !replay_->is_action_line(action.cause)) continue;
    const std::int64_t line = logged_later ? -1 : log_.action(t, action);
    switch (action.kind) {
      case controllers::ActionKind::freeze:
        if (action.value < 0) out.toggle_freeze = !out.toggle_freeze;
        else out.freeze = action.value > 0, out.toggle_freeze = false;
        break;
      case controllers::ActionKind::tap: router_.tempo().tap(now_ns); break;
      case controllers::ActionKind::style: request_style(action, out); break;
      case controllers::ActionKind::preset:
        if (std::string error = recall_preset(action.target.view(), action.value, now_ns, line); !error.empty())
          live::log_warning(error);
        else recalled = true;
        break;
      case controllers::ActionKind::play:
      case controllers::ActionKind::pause:
        // Through transport.playing, so the panel and the log show it; this very frame.
        if (transport_ids_.declared()) {
          router_.change(transport_ids_.playing, action.kind == controllers::ActionKind::play ? 1.0 : 0.0, line);
          recalled = true;
        }
        break;
      case controllers::ActionKind::restart:
        if (TransportTarget* aimed = aimed_target()) ++aimed->request.restarts;
        break;
      case controllers::ActionKind::cue_point:
      case controllers::ActionKind::jump: {
        // The cue: the action's value (OSC), else its target (a binding's "N"), else 0.
        int cue = action.value >= 0 ? static_cast<int>(action.value) : 0;
        if (action.value < 0 && action.target.view().size() == 1) cue = action.target.view()[0] - '0';
        if (TransportTarget* aimed = aimed_target()) {
          capture::TransportRequest& r = aimed->request;
          if (action.kind == controllers::ActionKind::jump) ++r.jumps, r.jump_cue = cue;
          else ++r.cue_sets, r.set_cue = cue;
        }
        break;
      }
      case controllers::ActionKind::input:
        if (action.target.view().substr(0, 2) == "b.") {
          out.input_b.assign(action.target.view().substr(2));
          out.input_b_cause = action.cause;
        } else {
          out.input = action.target;
          out.input_cause = action.cause;
        }
        break;
      case controllers::ActionKind::cue: out.cue = action.target; break;
      case controllers::ActionKind::reseed:
        // Through the router, caused by this line: logged, sent as feedback
        // and replayed as the parameter change it is, in this very frame.
        if (reseed(action.target.view(), line)) recalled = true;
        break;
      case controllers::ActionKind::none: break;
    }
  }
  note_transport_changes();
  if (recalled) {  // a preset's first step (all of it, without a fade) shows in this very frame
    router_.apply(now_ns, applied_, actions_);
    for (const controllers::AppliedChange& change : applied_)
      log_.param(t, params_.spec(change.id), change.value, change.cause);
    note_forwarded_changes();
    note_transport_changes();
  }
  update_transport(t);
  publish_feedback();
  forward_changes();
  out.style_switches = style_requests_;
  return out;
}

// A style action of the frame: the last request, and one of the frame's
// requests (a later one for the same input replaces it). Replayed, the line
// that logged it names the input it took effect in, if a bank's.
void Controls::request_style(const controllers::Action& action, FrameActions& out) {
  out.switch_style = true;
  out.style = action.target;
  out.style_cause = action.cause;
  const int input = replay_ ? replay_->action_input(action.cause) : -1;
  std::erase_if(style_requests_, [&](const StyleRequest& r) { return r.input == input; });
  const std::int64_t from = replay_ && action.value >= 0.0 ? std::llround(action.value) : -1;
  style_requests_.push_back({action.target, action.cause, input, from});
}

void Controls::attach_transport(capture::ClipTransport& transport, const live::TransportParamIds& ids) {
  transport_ids_ = ids;
  transports_.resize(std::max<std::size_t>(transports_.size(), 1));
  TransportTarget& own = transports_[0];
  own.transport = &transport;
  if (replay_) {
    std::vector<capture::TransportDecision> followed;
    for (const controllers::TransportLine& d : replay_->transport_decisions_of(0))
      followed.push_back({d.frame, {d.playing, d.speed, d.loop_in, d.loop_out, d.position}});
    transport.follow(std::move(followed));
    return;
  }
  live::read_transport_params(ids, params_, own.request);
  seen_ = own.request;
  if (ids.declared()) {
    // The clip starts where transport.scrub points (0: its first frame).
    ++own.request.seeks;
    own.request.seek_to = params_.value(ids.scrub);
  }
  transport.request(own.request);
}

void Controls::adopt_transport(std::size_t input, Controls& own, const live::TransportParamIds& ids) {
  if (own.transports_.empty() || !own.transports_[0].transport || input == 0) return;
  if (!transport_ids_.declared()) {
    transport_ids_ = ids;
    live::read_transport_params(ids, params_, seen_);
  }
  transports_.resize(std::max(transports_.size(), input + 1));
  TransportTarget& target = transports_[input];
  target = own.transports_[0];  // its request as its own controls made it (the deck's values, its start)
  own.transports_.clear();      // its own controls drive it no more
  if (replay_) {
    std::vector<capture::TransportDecision> followed;
    for (const controllers::TransportLine& d : replay_->transport_decisions_of(static_cast<std::int64_t>(input)))
      followed.push_back({d.frame, {d.playing, d.speed, d.loop_in, d.loop_out, d.position}});
    target.transport->follow(std::move(followed));
  }
}

void Controls::note_transport_changes() {
  TransportTarget* aimed = aimed_target();
  if (!aimed || replay_ || !transport_ids_.declared()) return;
  for (const controllers::AppliedChange& change : applied_)
    if (change.id == transport_ids_.scrub) {
      ++aimed->request.seeks;
      aimed->request.seek_to = change.value;
    }
}

void Controls::update_transport(double t) {
  if (transports_.empty()) return;
  if (!replay_ && transport_ids_.declared()) {
    // The values that moved since the last frame, to the aimed transport
    // (with one input: every value, as the transport.* parameters hold them).
    capture::TransportRequest now = seen_;
    live::read_transport_params(transport_ids_, params_, now);
    if (TransportTarget* aimed = aimed_target()) {
      capture::TransportRequest& r = aimed->request;
      if (now.playing != seen_.playing) r.playing = now.playing;
      if (now.speed != seen_.speed) r.speed = now.speed;
      if (now.loop_in != seen_.loop_in) r.loop_in = now.loop_in;
      if (now.loop_out != seen_.loop_out) r.loop_out = now.loop_out;
      aimed->transport->request(r);
    }
    seen_ = now;
  }
  capture::TransportDecision d;
  for (std::size_t input = 0; input < transports_.size(); ++input) {
    if (!transports_[input].transport) continue;
    while (transports_[input].transport->take_decision(d)) {
      const capture::TransportState& s = d.state;
      log_.transport(t, {d.frame, s.playing, s.speed, s.loop_in, s.loop_out, s.position, static_cast<std::int64_t>(input)});
    }
  }
}

void Controls::log_stand_ins(double t, std::size_t input, live::Engine& engine) {
  std::int64_t frame = 0, first = -1, count = 0;
  while (engine.take_stand_in(frame)) {
    if (count > 0 && frame == first + count) {
      ++count;
      continue;
    }
    if (count > 0) log_.stand_in(t, static_cast<std::int64_t>(input), first, count);
    first = frame;
    count = 1;
  }
  if (count > 0) log_.stand_in(t, static_cast<std::int64_t>(input), first, count);
}

void Controls::publish_feedback() {
  if (!osc_feedback_ && !oscquery_ && !midi_out_) return;
  // Whatever moved a parameter (a device, the panel, a preset's fade, an LFO) shows here, once a frame.
  feedback_changes_.clear();
  for (std::size_t i = 0; i < feedback_sent_.size(); ++i) {
    const auto id = static_cast<live::ParamId>(i);
    const double value = params_.value(id);
    if (value == feedback_sent_[i]) continue;
    feedback_sent_[i] = value;
    feedback_changes_.push_back({id, params_.to_control(id, value)});
  }
  if (osc_feedback_) osc_feedback_->publish(feedback_changes_);
  if (oscquery_ && !feedback_changes_.empty()) oscquery_->publish(params_);
  if (midi_out_) midi_feedback_.frame(params_, [this](const controllers::MidiBytes& m) { midi_out_->send(m); });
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
  if (!watch_) {
    watch_ = std::make_unique<FileWatch>(params_);
    watch_->seed_presets(std::make_unique<PresetShelf>(*shelf_), presets_generation_);
    if (watch_bindings_) watch_->seed_bindings(bindings_path_, bindings_stamp_);
    watch_->start();
  }
  std::unique_ptr<PresetShelf> presets;
  std::unique_ptr<controllers::Bindings> bindings;
  std::uint64_t generation = 0;
  if (watch_->take(presets, generation, bindings)) {
    if (presets && generation == presets_generation_) {
      presets.swap(shelf_);  // the old shelf goes back
      presets_ = on_shelf(style_);
      if (!presets_) {  // (the watcher keeps every library it was given: not reached)
        presets.swap(shelf_);
        presets_ = on_shelf(style_);
      }
    }
    if (bindings) {
      if (std::string error = router_.set_bindings(*bindings); !error.empty()) {
        live::log_error(bindings_path_.string() + ": " + error + " (those bindings are left out)");
      } else {
        live::log_info("bindings reloaded: " + bindings_path_.string());
      }
      bindings_changed();
      restart_hid();
      log_.bindings(t, "reload", bindings_path_.string());
    }
    watch_->retire(std::move(presets), std::move(bindings));
  }
  controllers::Binding learned;
  if (router_.take_learned(learned)) {
    bindings_changed();
    log_.bindings(t, "learned", learned.param);
    if (!bindings_path_.empty()) {
      if (std::string error = controllers::save_bindings(bindings_path_, router_.bindings()); !error.empty())
        live::log_error(error);
      std::error_code ec;
      bindings_stamp_ = std::filesystem::last_write_time(bindings_path_, ec);
      if (watch_bindings_) watch_->seed_bindings(bindings_path_, bindings_stamp_);  // not a change to reload
    }
  }
  log_.flush();
}

std::uint64_t Controls::file_looks() const { return watch_ ? watch_->looks() : 0; }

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
  update_transport(last_t_);  // the decisions of frames ingested after the last one shown
  if (watch_) watch_->stop();
  if (osc_) osc_->stop();
  if (osc_feedback_) osc_feedback_->stop();
  if (forward_) forward_->stop();
  if (oscquery_) oscquery_->stop();
  if (midi_) midi_->stop();
  if (midi_out_) midi_out_->stop();
  hid_.reset();
  log_.flush();
  log_.close();
}

}  // namespace cubism::app
