// The input bank's frame: its clocks, the triggers, the parameters passed
// on, the shown inputs drawn and crossfaded. See input_bank.hpp.
#include "app/input_bank.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>

#include "capture/frame.hpp"
#include "live/echo.hpp"
#include "live/log.hpp"
#include "render/gl.hpp"
#include "render/render_target.hpp"

namespace cubism::app {

namespace {

constexpr double kBeatsPerBar = 4.0;  // the tempo's bar (controllers/tempo.hpp counts beats)
constexpr std::string_view kBankParams[] = {"mix.input_fade=", "mix.quantize="};

// A source's frames fitted into width x height (see letterboxed()).
class LetterboxSource final : public capture::FrameSource {
 public:
  LetterboxSource(std::unique_ptr<capture::FrameSource> inner, int width, int height)
      : inner_(std::move(inner)), width_(width), height_(height) {}

  std::string open() override { return inner_->open(); }
  void close() override { inner_->close(); }
  std::int64_t outages() const override { return inner_->outages(); }
  void apply_controls(const capture::CameraControls& controls) override { inner_->apply_controls(controls); }
  capture::SourceInfo describe() const override {
    capture::SourceInfo info = inner_->describe();
    info.width = width_;
    info.height = height_;
    return info;
  }

  capture::NextResult next(std::chrono::milliseconds timeout) override {
    capture::NextResult result = inner_->next(timeout);
    if (result.status != capture::NextStatus::frame || !result.frame.valid()) return result;
    std::shared_ptr<capture::PixelBuffer> fitted = pool_.acquire(width_, height_);
    fit(*result.frame.pixels, *fitted);
    result.frame.pixels = std::move(fitted);
    result.frame.width = width_;
    result.frame.height = height_;
    return result;
  }

 private:
  // Bilinear, into the centred rectangle of the input's aspect; the bars black.
  void fit(const capture::PixelBuffer& in, capture::PixelBuffer& out) const {
    std::fill(out.rgb.begin(), out.rgb.end(), std::uint8_t{0});
    if (in.width <= 0 || in.height <= 0) return;
    const double scale = std::min(static_cast<double>(width_) / in.width, static_cast<double>(height_) / in.height);
    const render::Letterbox box = render::fit_rect(width_, height_, in.width, in.height, render::Fit::letterbox);
    const int w = std::min(box.width, width_), h = std::min(box.height, height_);
    const int x0 = box.x, y0 = height_ - box.y - h;  // the box's GL rows counted from the top
    for (int y = 0; y < h; ++y) {
      const double sy = std::clamp((y + 0.5) / scale - 0.5, 0.0, in.height - 1.0);
      const int iy = static_cast<int>(sy);
      const int iy1 = std::min(iy + 1, in.height - 1);
      const double fy = sy - iy;
      std::uint8_t* row = out.pixel(x0, y0 + y);
      for (int x = 0; x < w; ++x) {
        const double sx = std::clamp((x + 0.5) / scale - 0.5, 0.0, in.width - 1.0);
        const int ix = static_cast<int>(sx);
        const int ix1 = std::min(ix + 1, in.width - 1);
        const double fx = sx - ix;
        const std::uint8_t *a = in.pixel(ix, iy), *b = in.pixel(ix1, iy), *c = in.pixel(ix, iy1), *d = in.pixel(ix1, iy1);
        for (int ch = 0; ch < 3; ++ch) {
          const double top = a[ch] + (b[ch] - a[ch]) * fx, bottom = c[ch] + (d[ch] - c[ch]) * fx;
          row[x * 3 + ch] = static_cast<std::uint8_t>(std::lround(top + (bottom - top) * fy));
        }
      }
    }
  }

  std::unique_ptr<capture::FrameSource> inner_;
  int width_, height_;
  capture::FramePool pool_;
};

}  // namespace

std::unique_ptr<capture::FrameSource> letterboxed(std::unique_ptr<capture::FrameSource> source, int width, int height) {
  const capture::SourceInfo info = source->describe();
  if (info.width == width && info.height == height) return source;
  return std::make_unique<LetterboxSource>(std::move(source), width, height);
}

BankParamIds declare_bank_params(live::ParamSet& params) {
  BankParamIds ids;
  ids.input_fade = params.add_real("mix.input_fade", 0.0, 10.0, 0.0, "s",
                                   "with an input bank: an input switch crossfades over this long (0: a cut)");
  ids.quantize = params.add_choice("mix.quantize", {"off", "beat", "bar"}, 0,
                                   "input switches, style switches and preset recalls wait for the next beat or bar");
  return ids;
}

BankParamIds find_bank_params(const live::ParamSet& params) {
  BankParamIds ids;
  ids.input_fade = params.find("mix.input_fade").value_or(-1);
  ids.quantize = params.find("mix.quantize").value_or(-1);
  return ids;
}

std::string apply_bank_sets(const std::vector<std::string>& bank_sets, const std::string& quantize,
                            live::ParamSet& params) {
  for (const std::string& assignment : bank_sets)
    if (std::string error = params.set_text(assignment); !error.empty()) return "--set " + error;
  if (quantize != "off")
    if (std::string error = params.set_text("mix.quantize=" + quantize); !error.empty()) return "--quantize " + error;
  return {};
}

std::string bank_inputs(const SessionOptions& options, Deck& out) {
  out = {};
  if (!options.deck_file.empty())
    return load_deck(options.deck_file, options.presets_folder, out);
  std::vector<std::string> uris{options.input};
  uris.insert(uris.end(), options.more_inputs.begin(), options.more_inputs.end());
  for (std::size_t i = 0; i < uris.size(); ++i) {
    DeckScene scene;
    scene.config.input = uris[i];
    // The name a trigger may call it by: a file's stem, else the URI as given.
    const std::filesystem::path path(uris[i]);
    scene.config.name = uris[i].find(':') == std::string::npos ? path.stem().string() : uris[i];
    scene.config.style = options.style;
    scene.config.style_b = options.style_b;
    scene.config.preset = options.preset;
    scene.config.shards = options.shards_file;
    scene.config.camera_size = options.camera_size;
    scene.config.camera_fps = options.camera_fps;
    for (std::size_t j = 0; j < i; ++j)
      if (uris[j] == uris[i])
        return "--input " + live::shortened(uris[i]) + ": given twice (inputs " + std::to_string(j) + " and " +
               std::to_string(i) + "); a deck may show one input in two scenes";
    out.scenes.push_back(std::move(scene));
  }
  return {};
}

void split_bank_sets(std::vector<std::string>& sets, std::vector<std::string>& bank_sets) {
  std::vector<std::string> kept;
  for (std::string& assignment : sets) {
    const bool bank = std::any_of(std::begin(kBankParams), std::end(kBankParams),
                                  [&](std::string_view prefix) { return assignment.rfind(prefix, 0) == 0; });
    (bank ? bank_sets : kept).push_back(std::move(assignment));
  }
  sets = std::move(kept);
}

void split_bank_sets(SessionOptions& options, std::vector<std::string>& bank_sets) {
  split_bank_sets(options.sets, bank_sets);
}

Failure make_bank_inputs(const Deck& deck, SessionOptions& base, bool paced, bool transport_option,
                         SharedInputs& shared, const ConfigureControls& input0_controls,
                         std::vector<InputBank::Input>& out) {
  out.clear();
  for (std::size_t i = 0; i < deck.scenes.size(); ++i) {
    const SceneConfig& config = deck.scenes[i].config;
    base.loop = deck.scenes[i].transport.loop;  // false: its last frame holds
    // Through its transport where the deck or --transport says, or (render) where the log has its transport lines.
    const controllers::ControlReplay* replay = i > 0 ? out[0].scene->controls().replayed() : nullptr;
    base.transport = plays_through_transport(deck.scenes[i], transport_option) ||
                     (replay && !replay->transport_decisions_of(static_cast<std::int64_t>(i)).empty() &&
                      !SharedInputs::shared(config.input));
    SceneOrFailure made = make_configured_scene(config, base, paced, shared, false, i == 0 ? &input0_controls : nullptr,
                                                i == 0 ? 0 : base.width, i == 0 ? 0 : base.height);
    if (made.failure)
      return Failure::of(made.failure.kind, "input " + std::to_string(i) + " (" + config.name + "): " + made.failure.message);
    if (i == 0) {  // the picture's size: the first input's (or --size, fitted to it); the others drawn at it
      base.width = made.scene->prepared().picture_width;
      base.height = made.scene->prepared().picture_height;
    }
    InputBank::Input input;
    input.name = config.name;
    input.scene = std::move(made.scene);
    out.push_back(std::move(input));
  }
  return {};
}

InputBank::InputBank(std::vector<Input> inputs, const Deck& deck, const BankParamIds& ids)
    : inputs_(std::move(inputs)), deck_scenes_(deck.scenes), ids_(ids) {
  live::ParamSet& master = inputs_[0].scene->prepared().params;
  for (std::size_t i = 1; i < inputs_.size(); ++i) {
    const live::ParamSet& own = inputs_[i].scene->prepared().params;
    std::vector<live::ParamId>& map = inputs_[i].from_master;
    map.assign(master.size(), -1);
    for (std::size_t id = 0; id < master.size(); ++id)
      if (const auto found = own.find(master.spec(static_cast<live::ParamId>(id)).name)) map[id] = *found;
  }
  // The bank's own parameters on every scene: input 0's (--set, --quantize)
  // first, then a deck scene's own `set` of them over that (checked when the
  // deck was read): a switch into a scene crossfades and waits as its own say,
  // until a knob moves them (passed on, as every parameter is).
  own_ids_.resize(inputs_.size());
  for (std::size_t i = 0; i < inputs_.size(); ++i) {
    live::ParamSet& own = inputs_[i].scene->prepared().params;
    own_ids_[i] = find_bank_params(own);
    if (i > 0)
      for (auto [from, to] : {std::pair{ids_.input_fade, own_ids_[i].input_fade}, {ids_.quantize, own_ids_[i].quantize}})
        if (from >= 0 && to >= 0) own.set(to, master.value(from));
  }
  for (std::size_t i = 0; i < inputs_.size() && i < deck_scenes_.size(); ++i)
    for (const std::string& assignment : deck_scenes_[i].bank_sets)
      if (std::string error = inputs_[i].scene->prepared().params.set_text(assignment); !error.empty())
        live::log_warning("input " + std::to_string(i) + ": " + error);
  master.snapshot(passed_on_);
  crossfade_id_ = inputs_[0].scene->prepared().mix_ids.crossfade;
  for (std::size_t i = 0; i < inputs_.size(); ++i) inputs_[i].scene->join_bank(inputs_[0].scene->controls(), i);
  // Every file input's clip transport is driven by input 0's controls (the
  // performer's), which log each one's decisions with its input's number;
  // the transport.* parameters and actions act on the shown input's alone
  // (Controls::aim_transport).
  Controls& performer = inputs_[0].scene->controls();
  for (std::size_t i = 1; i < inputs_.size(); ++i)
    performer.adopt_transport(i, inputs_[i].scene->controls(), inputs_[0].scene->prepared().transport_ids);
  if (!performer.replayed())
    for (std::size_t i = 0; i < inputs_.size() && i < deck.scenes.size(); ++i)
      start_transport(performer, i, deck.scenes[i].transport);
  // A replayed log of a bigger bank: its lines for the inputs this one lacks switch nothing.
  if (const controllers::ControlReplay* replay = inputs_[0].scene->controls().replayed())
    if (const int highest = replay->highest_action_input(); highest >= static_cast<int>(inputs_.size()))
      live::log_warning("the control log names input " + std::to_string(highest) + " and this bank has " +
                        std::to_string(inputs_.size()) + " inputs: its lines for the inputs it lacks are not replayed");
}

void InputBank::preview_cued(bool wanted) {
  preview_cued_ = wanted;
  for (Input& input : inputs_) input.scene->mixer().draw_layers_apart(wanted);  // the shown input's layer previews
}

bool plays_through_transport(const DeckScene& scene, bool transport_option) {
  return scene.transport.enabled.value_or(transport_option) && !SharedInputs::shared(scene.config.input);
}

void start_transport(Controls& performer, std::size_t input, const DeckTransport& deck) {
  capture::TransportRequest* request = performer.transport_request_of(input);
  if (!request) return;
  capture::ClipTransport& transport = *performer.transport_of(input);
  // Loop points in clip frames, as fractions of the clip (loop_range rounds them back to those frames).
  const double last = static_cast<double>(std::max<std::int64_t>(transport.clip_frames(), 1) - 1);
  auto fraction = [&](double frame) { return last > 0.0 ? std::clamp(frame / last, 0.0, 1.0) : 0.0; };
  if (deck.playing) request->playing = *deck.playing;
  if (deck.speed) request->speed = *deck.speed;
  if (deck.loop_in) request->loop_in = fraction(*deck.loop_in);
  if (deck.loop_out) request->loop_out = fraction(*deck.loop_out);
  if (deck.cues) transport.set_cue_points(*deck.cues);
  // It starts where a restart goes: the loop's in point (its out point in reverse).
  if (deck.loop_in || deck.loop_out || deck.speed) {
    ++request->seeks;
    request->seek_to = request->speed < 0.0 ? request->loop_out : request->loop_in;
  }
  performer.hand_transport_request(input);
}

void InputBank::start() {
  for (Input& input : inputs_) input.scene->start();
}

bool InputBank::advance(double elapsed) {
  elapsed_ = elapsed;
  for (Input& input : inputs_) {
    live::Engine& engine = input.scene->engine();
    if (const std::int64_t seen = engine.frames_in(); seen != input.frames_seen) {
      input.frames_seen = seen;
      input.last_input = std::chrono::steady_clock::now();
    }
    const std::int64_t last = engine.ended() ? engine.last_frame() : -1;
    input.newest = engine.newest_ingested();
    input.t = input.time->next(input.newest, elapsed, last);
    if (input.t) input.scene->hold_overlay_frame(*input.t);
    // Every input keeps filling its cube on the GPU: a switch to it uploads nothing at once.
    input.scene->upload(true, input.newest);
  }
  if (inputs_[0].t) log_t_ = *inputs_[0].t;
  // The frames each input's analysis stood in for, to the control log (render stands them in again).
  for (std::size_t i = 0; i < inputs_.size(); ++i)
    inputs_[0].scene->controls().log_stand_ins(log_t_, i, inputs_[i].scene->engine());
  return inputs_[0].t.has_value();
}

FrameActions InputBank::take_controls(std::int64_t now_ns, double beats) {
  Scene& master = *inputs_[0].scene;
  master_actions_ = master.take_controls(log_t_, now_ns);
  if (!master_actions_.input.empty())
    trigger(master_actions_.input.view(), master_actions_.input_cause, beats, Kind::input);
  if (!master_actions_.input_b.empty())
    trigger(master_actions_.input_b.view(), master_actions_.input_b_cause, beats, Kind::input_b);
  if (!master_actions_.cue.empty()) trigger(master_actions_.cue.view(), -1, beats, Kind::cue);
  master.begin_frame();
  pass_on_changes();
  for (std::size_t i = 1; i < inputs_.size(); ++i) {
    Input& input = inputs_[i];
    input.scene->take_controls(input.t.value_or(0.0), now_ns);
    input.scene->request_style(master_actions_.style_switches);  // the performer's, or a replayed line's for it
    input.scene->begin_frame();
  }
  for (Input& input : inputs_) {
    if (master_actions_.freeze) input.time->freeze(*master_actions_.freeze);
    if (master_actions_.toggle_freeze) input.time->toggle_freeze();
  }
  if (master_actions_.toggle_freeze) master.controls().freeze_toggled(inputs_[0].time->frozen());  // to the peers
  return master_actions_;
}

bool InputBank::advance_rendered(const std::vector<std::optional<double>>& times) {
  elapsed_ = 0.0;
  for (std::size_t i = 0; i < inputs_.size(); ++i) {
    Input& input = inputs_[i];
    input.t = i < times.size() ? times[i] : std::nullopt;
    input.newest = input.scene->engine().newest_ingested();
    input.last_input = std::chrono::steady_clock::now();  // render waits for no frame: never quiet
    if (input.t) input.scene->hold_overlay_frame(*input.t);
    input.scene->upload(false);
  }
  if (inputs_[0].t) log_t_ = *inputs_[0].t;
  return inputs_[0].t.has_value();
}

FrameActions InputBank::take_logged_controls(std::int64_t now_ns, double beats) {
  FrameActions actions = take_controls(now_ns, beats);
  for (std::optional<Trigger>* pending : {&pending_, &pending_b_})
    if (*pending) (*pending)->at_beat = -std::numeric_limits<double>::infinity();
  return actions;
}

// Input 0's changes since the last frame, to every other scene that has the
// parameter: through its router, so they are applied at its frame's start.
void InputBank::pass_on_changes() {
  const live::ParamSnapshot& now = inputs_[0].scene->snapshot();
  for (std::size_t id = 0; id < now.size(); ++id) {
    const auto master_id = static_cast<live::ParamId>(id);
    if (now[master_id] == passed_on_[master_id]) continue;
    for (std::size_t i = 1; i < inputs_.size(); ++i)
      if (const live::ParamId own = inputs_[i].from_master[id]; own >= 0)
        inputs_[i].scene->controls().change(own, now[master_id]);
  }
  passed_on_ = now;
}

void InputBank::trigger(std::string_view target, std::int64_t cause, double beats, Kind kind) {
  const std::optional<std::size_t> index = find_deck_input(deck_scenes_, target);
  if (!index) {
    const char* what = kind == Kind::cue ? "cue" : kind == Kind::input_b ? "b/input" : "input";
    live::log_warning(std::string(what) + ": no input \"" + live::shortened(target) + "\" (0 .. " +
                      std::to_string(inputs_.size() - 1) + " or a name)");
    return;
  }
  if (kind == Kind::cue) {
    // Every input is open and filling already: a cue only marks the one to come.
    cued_ = *index;
    char said[160];
    std::snprintf(said, sizeof said, "cue: input %zu (%s)", *index, inputs_[*index].name.c_str());
    live::log_info(said);
    return;
  }
  // A stopped tempo (MIDI stop) has no next beat: nothing waits for one.
  // The input switched to says how long it waits (its mix.quantize).
  const bool running = inputs_[0].scene->controls().router().tempo().running();
  const live::ParamId own_quantize = own_ids_[*index].quantize;
  const int quantize = own_quantize >= 0 && running ? inputs_[*index].scene->snapshot().integer(own_quantize) : 0;
  double at_beat = -std::numeric_limits<double>::infinity();
  if (quantize == 1) at_beat = std::floor(beats) + 1.0;
  if (quantize == 2) at_beat = (std::floor(beats / kBeatsPerBar) + 1.0) * kBeatsPerBar;
  (kind == Kind::input_b ? pending_b_ : pending_) = Trigger{*index, cause, at_beat};
}

// Whether a trigger quantised to `at_beat` still waits at `beats`. None
// waits more than a bar, as Controls::quantize holds style switches: a beat
// count that went back (a MIDI start counts from 0 again; Link joining a
// session renumbers the beats, the phase kept) would hold it for as long as
// the count takes to come back, and a stopped tempo (MIDI stop) has no next
// beat at all.
bool InputBank::waits(const Trigger& trigger, double beats) const {
  if (beats >= trigger.at_beat) return false;
  if (!inputs_[0].scene->controls().router().tempo().running()) return false;
  return trigger.at_beat - beats <= kBeatsPerBar;
}

void InputBank::take_pending_b(double beats) {
  if (!pending_b_ || waits(*pending_b_, beats)) return;
  const std::size_t to = pending_b_->input;
  if (to != shown_ && !inputs_[to].t) {  // its look-ahead fills
    ++held_frames_;
    return;
  }
  const std::optional<std::size_t> b = to == shown_ ? std::nullopt : std::optional<std::size_t>(to);
  if (b != b_input_) {
    b_input_ = b;
    ++switches_;
    inputs_[0].scene->controls().input_switched(log_t_, to, pending_b_->cause, true);
    char said[160];
    if (b) std::snprintf(said, sizeof said, "layer b: input %zu (%s)", to, inputs_[to].name.c_str());
    else std::snprintf(said, sizeof said, "layer b: back on the shown input");
    live::log_info(said);
  }
  pending_b_.reset();
}

void InputBank::take_pending(std::int64_t now_ns, double beats) {
  if (!pending_ || waits(*pending_, beats)) return;  // quantised: it waits for its beat
  const std::size_t to = pending_->input;
  if (to == shown_ && !incoming_) {
    pending_.reset();  // shown already
    return;
  }
  if (!inputs_[to].t) {  // its look-ahead fills: the current picture stays meanwhile
    ++held_frames_;
    return;
  }
  // The fade into it: its own mix.input_fade.
  const live::ParamId own_fade = own_ids_[to].input_fade;
  const double seconds = own_fade >= 0 ? inputs_[to].scene->snapshot()[own_fade] : 0.0;
  outgoing_.reset();  // a crossfade still running ends here: its input is shown whole
  incoming_ = false;
  if (seconds > 0.0 && to != shown_) {
    outgoing_ = shown_;
    incoming_ = true;
    fade_start_ns_ = now_ns;
    fade_seconds_ = seconds;
    fade_ = 0.0f;
  }
  shown_ = to;
  inputs_[0].scene->controls().aim_transport(to);  // the transport controls act on the shown input's
  ++switches_;
  inputs_[0].scene->controls().input_switched(log_t_, to, pending_->cause, false);
  if (b_input_ == to) b_input_.reset();  // layer b was on it: back on the shown input
  char said[160];  // formatted in place: a switch in the frame loop allocates nothing
  if (incoming_) std::snprintf(said, sizeof said, "input %zu: %s (crossfade %.2f s)", to, inputs_[to].name.c_str(), seconds);
  else std::snprintf(said, sizeof said, "input %zu: %s", to, inputs_[to].name.c_str());
  live::log_info(said);
  pending_.reset();
}

void InputBank::frame_of(Input& input, std::int64_t now_ns, double beats) {
  // An input gone quiet fades to the outage still, if there is one (as live's one input does).
  const bool quiet = std::chrono::steady_clock::now() - input.last_input > std::chrono::seconds(1) &&
                     !input.scene->engine().ended();
  input.scene->mixer().input_quiet(quiet, elapsed_);
  input.scene->slice(*input.t, now_ns, beats);
  input.scene->draw();
}

bool InputBank::draw(std::int64_t now_ns, double beats) {
  take_pending(now_ns, beats);
  take_pending_b(beats);
  if (incoming_) {
    const double done = static_cast<double>(now_ns - fade_start_ns_) / (fade_seconds_ * 1e9);
    // Just above 0 at its first frame: a crossfade frame is never the outgoing input alone.
    fade_ = static_cast<float>(std::clamp(done, 0.001, 1.0));
    if (!(done < 1.0) || !outgoing_ || !inputs_[*outgoing_].t) {
      incoming_ = false;
      outgoing_.reset();
    }
  }
  Input& shown = inputs_[shown_];
  cued_picture_ = nullptr;
  b_picture_ = nullptr;
  if (!shown.t) return false;
  // Every input takes in the style switches its engine has caught up, shown
  // or not: each is logged at the frame it shows in that input (stamped
  // input 0's time, as the log is), and a replay switches it there.
  for (Input& input : inputs_) input.scene->take_style_switches(log_t_, now_ns);
  frame_of(shown, now_ns, beats);
  picture_ = &shown.scene->picture();
  render::Compositor& compositor = shown.scene->gpu().tools.compositor;
  if (incoming_) {
    Input& outgoing = inputs_[*outgoing_];
    frame_of(outgoing, now_ns, beats);
    compositor.lay_over(shown.scene->picture(), fade_, outgoing.scene->picture());
    picture_ = &outgoing.scene->picture();
  }
  // Layer b's own input over it all, by the crossfader (a crossfade of layer a's input above it).
  if (b_input_ && *b_input_ != shown_ && (!outgoing_ || *b_input_ != *outgoing_) && inputs_[*b_input_].t) {
    Input& b = inputs_[*b_input_];
    frame_of(b, now_ns, beats);
    const float crossfade = crossfade_id_ >= 0 ? inputs_[0].scene->snapshot().real(crossfade_id_) : 0.0f;
    compositor.lay_over(b.scene->picture(), crossfade, *picture_);
    b_picture_ = &b.scene->picture();
  }
  // The cued input's picture for its preview: drawn here unless drawn above.
  if (preview_cued_ && cued_ && inputs_[*cued_].t) {
    const std::size_t cued = *cued_;
    const bool outgoing = incoming_ && outgoing_ && cued == *outgoing_;
    const bool drawn = cued == shown_ || outgoing || (b_input_ && cued == *b_input_);
    if (!drawn) frame_of(inputs_[cued], now_ns, beats);
    // The outgoing input's picture holds the crossfade: the cued one's own is not there to show.
    if (!outgoing) cued_picture_ = &inputs_[cued].scene->picture();
  }
  return true;
}

}  // namespace cubism::app
