// Engine: the capture and analysis loops, and their synchronous twin.
#include "live/engine.hpp"

#include <algorithm>
#include <cstdlib>
#include <chrono>
#include <cmath>
#include <utility>

#include <opencv2/core/utility.hpp>

namespace cubism::live {

using namespace std::chrono_literals;

namespace {

std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

Engine::Engine(std::unique_ptr<capture::FrameSource> source, std::vector<Style*> styles, std::size_t active,
               const ParamSet& params, const EngineOptions& options)
    : source_(std::move(source)),
      info_(source_->describe()),
      cube_(options.past, options.lookahead),
      analysis_ids_(find_analysis_params(params)),
      always_(options.always),
      camera_ids_(options.camera),
      second_cube_(options.past, options.lookahead) {
  add_layer(std::move(styles), active);
  frame_level_.assign(static_cast<std::size_t>(std::max(1, cube_.capacity())), 0);
  params.snapshot(published_params_);
  params.snapshot(ingest_params_);
  if (const char* slow = std::getenv("CUBISM_TEST_SLOW_ANALYSIS_MS")) slow_analysis_ms_ = std::clamp(std::atoi(slow), 0, 1000);
}

Engine::~Engine() { stop(); }

void Engine::start() {
  if (running_.exchange(true)) return;
  // The summed-area ring is large (4 channels of 64 bits a pixel, a layer a
  // held frame: hundreds of MB); made on the first frame it stalled the
  // analysis for most of a second and dropped frames. Made here, before
  // capture starts, at the size the analysis will give the first frame, and
  // mapped here too: the first frames' layers would otherwise fault their
  // pages in and cost twice what later ones do.
  {
    std::lock_guard lock(params_mutex_);
    ingest_params_ = published_params_;
  }
  // The cube's slots get the fields the analysis will write, sized here
  // for the same reason.
  const AnalysisNeeds needs = current_needs();
  if (needs.any() && info_.width > 0 && info_.height > 0) {
    const AnalysisSettings settings = analysis_ids_.read(ingest_params_);
    const double scale = std::min(1.0, static_cast<double>(settings.height) / info_.height);
    const int width = std::max(1, static_cast<int>(info_.width * scale + 0.5));
    const int height = std::max(1, static_cast<int>(info_.height * scale + 0.5));
    if (gives_sums(needs)) cube_.reserve_sums(width, height, /*map_now=*/true);
    cube_.for_each_analysis([&](FrameAnalysis& analysis) { FrameAnalyser::size_fields(needs, width, height, analysis); });
  }
  capture_thread_ = std::thread([this] { capture_loop(); });
  if (second_source_) second_thread_ = std::thread([this] { second_capture_loop(); });
  analysis_thread_ = std::thread([this] { analysis_loop(); });
}

void Engine::stop() {
  if (!running_.exchange(false)) return;
  queue_.close();
  if (capture_thread_.joinable()) capture_thread_.join();
  if (second_thread_.joinable()) second_thread_.join();
  if (analysis_thread_.joinable()) analysis_thread_.join();
}

void Engine::publish_params(const ParamSnapshot& snapshot) {
  std::lock_guard lock(params_mutex_);
  published_params_ = snapshot;  // same size every time: no allocation
}

std::string Engine::error() const {
  std::lock_guard lock(error_mutex_);
  return error_;
}

void Engine::fail(const std::string& message) {
  {
    std::lock_guard lock(error_mutex_);
    error_ = message;
  }
  failed_.store(true);
}

void Engine::fail_recording(const std::string& message) {
  recorder_ = nullptr;  // analysis side only: no more frames go to it
  std::lock_guard lock(error_mutex_);
  recording_error_ = message;
}

std::string Engine::take_recording_error() {
  std::lock_guard lock(error_mutex_);
  return std::exchange(recording_error_, std::string());
}

void Engine::add_second_input(std::unique_ptr<capture::FrameSource> source) { second_source_ = std::move(source); }

std::string Engine::take_second_error() {
  std::lock_guard lock(error_mutex_);
  return std::exchange(second_error_, std::string());
}

void Engine::take_second(capture::Frame frame) {
  const std::int64_t n = second_next_++;
  second_cube_.prepare(n, std::move(frame));  // frames only: no analysis reads the second stream
  second_cube_.publish(n);
}

// Live: the second stream's own capture thread, until it ends or fails (then its last frames hold).
void Engine::second_capture_loop() {
  while (running_.load() && !second_ended_) {
    capture::NextResult result = second_source_->next(100ms);
    switch (result.status) {
      case capture::NextStatus::frame: take_second(std::move(result.frame)); break;
      case capture::NextStatus::timeout: break;
      case capture::NextStatus::error: {
        std::lock_guard lock(error_mutex_);
        second_error_ = result.message;
      }
        [[fallthrough]];
      case capture::NextStatus::end: second_ended_ = true; break;
    }
  }
}

void Engine::update_camera_controls() {
  if (!camera_ids_.declared()) return;
  capture::CameraControls controls;
  {
    std::lock_guard lock(params_mutex_);
    controls = read_camera_controls(camera_ids_, published_params_);
  }
  if (camera_controls_sent_ && controls == camera_controls_) return;
  camera_controls_ = controls;
  camera_controls_sent_ = true;
  source_->apply_controls(controls);
}

void Engine::capture_loop() {
  while (running_.load()) {
    update_camera_controls();
    capture::NextResult result;
    {
      const auto start = std::chrono::steady_clock::now();
      result = source_->next(100ms);
      if (result.status == capture::NextStatus::frame)
        times_.record(Stage::capture,
                      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count());
    }
    switch (result.status) {
      case capture::NextStatus::frame:
        frames_in_.fetch_add(1);
        queue_.push(std::move(result.frame));
        break;
      case capture::NextStatus::timeout:
        break;
      case capture::NextStatus::end:
      case capture::NextStatus::error:
        if (result.status == capture::NextStatus::error) fail(result.message);
        capture_done_.store(true);
        queue_.close();  // the analysis loop drains what is queued, then ends the stream
        return;
    }
  }
}

void Engine::analysis_loop() {
  // One core analyses, the other renders (docs/architecture.md, "Time"): OpenCV's own
  // worker threads would only fight the renderer for the second core.
  cv::setNumThreads(1);
  while (true) {
    // New frames come first; a switch being prepared goes on whenever none waits.
    std::optional<capture::Frame> frame = queue_.pop(preparing() ? 0ms : 100ms);
    if (frame) {
      // Stopping: the show is over, and what is still queued is not taken
      // (nor recorded, nor waited for by the recording).
      if (running_.load()) take(std::move(*frame));
      if (slow_analysis_ms_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(slow_analysis_ms_));
      continue;
    }
    if (capture_done_.load()) {  // closed by the capture loop and drained
      finish(next_index_ - 1);
      analysis_done_.store(true, std::memory_order_release);  // switch_style_if_idle takes over
      return;
    }
    if (!running_.load()) {
      analysis_done_.store(true, std::memory_order_release);
      return;
    }
    advance_switches();  // also a switch asked for while no frames come (a paused source)
  }
}

void Engine::add_layer(std::vector<Style*> styles, std::size_t active) {
  auto layer = std::make_unique<Layer>();
  layer->styles = std::move(styles);
  layer->active.store(active);
  layer->requested.store(active);
  layers_.push_back(std::move(layer));
}

void Engine::request_style(std::size_t index, std::size_t layer, std::int64_t from) {
  if (layer < layers_.size() && index < layers_[layer]->styles.size()) {
    layers_[layer]->requested_ns.store(steady_now_ns(), std::memory_order_relaxed);
    layers_[layer]->requested_from.store(from, std::memory_order_relaxed);  // published by `requested`'s release
    layers_[layer]->requested.store(index, std::memory_order_release);
    queue_.wake();  // live: the analysis thread starts it now, not with the next frame
  }
}

template <typename F>
void Engine::for_each_ingesting(F&& f) {
  for (const auto& layer : layers_) {
    f(*layer->styles[layer->active.load(std::memory_order_relaxed)]);
    const std::size_t outgoing = layer->outgoing.load(std::memory_order_acquire);
    if (outgoing != kNoStyle) f(*layer->styles[outgoing]);
  }
}

AnalysisNeeds Engine::current_needs() const {
  AnalysisNeeds needs = always_;
  for (const auto& layer : layers_) {
    needs |= layer->styles[layer->active.load(std::memory_order_relaxed)]->needs(ingest_params_).analysis;
    const std::size_t outgoing = layer->outgoing.load(std::memory_order_acquire);
    if (outgoing != kNoStyle) needs |= layer->styles[outgoing]->needs(ingest_params_).analysis;
  }
  return needs;
}

AnalysisNeeds Engine::target_needs() const {
  AnalysisNeeds needs = current_needs();
  for (const auto& layer : layers_)
    if (layer->preparing != kNoStyle) needs |= layer->styles[layer->preparing]->needs(ingest_params_).analysis;
  return needs;
}

bool Engine::preparing() const {
  for (const auto& layer : layers_)
    if (layer->preparing != kNoStyle) return true;
  return false;
}

bool Engine::holds_analysis(std::int64_t n, const AnalysisNeeds& needs) const {
  return cube_.slot(n).analysis.computed.covers(needs) && (!gives_sums(needs) || cube_.sums_hold(n));
}

void Engine::switch_style_if_idle() {
  if (running_.load() && !analysis_done_.load(std::memory_order_acquire)) return;
  while (advance_switches()) {
  }
}

void Engine::begin_switches() {
  for (const auto& layer : layers_) {
    const std::size_t wanted = layer->requested.load(std::memory_order_acquire);
    if (wanted == layer->active.load(std::memory_order_relaxed)) {
      // Asked back before it was ready: the one being prepared is dropped.
      if (layer->preparing != kNoStyle) switches_superseded_.fetch_add(1, std::memory_order_relaxed);
      layer->preparing = kNoStyle;
      continue;
    }
    if (wanted == layer->preparing) continue;
    // One crossfade at a time: the next switch waits until the main thread
    // lets the outgoing style go (it may be the one asked for, still shown).
    if (layer->outgoing.load(std::memory_order_acquire) != kNoStyle) continue;
    if (layer->preparing != kNoStyle) switches_superseded_.fetch_add(1, std::memory_order_relaxed);  // started over
    Style& style = *layer->styles[wanted];
    style.restart();  // neither active nor outgoing: the main thread does not slice it
    layer->preparing = wanted;
    layer->prepared_next = layer->prepared_from =
        catch_up_from(style, layer->requested_from.load(std::memory_order_relaxed));
  }
}

std::int64_t Engine::catch_up_from(const Style& style, std::int64_t from) const {
  const std::int64_t newest = cube_.newest();
  if (newest < 0) return 0;
  const StyleNeeds needs = style.needs(ingest_params_);
  std::int64_t first =
      std::max(cube_.oldest(), from >= 0 ? from : newest - cube_.lookahead() - 1 - std::max(0, needs.past));
  // Summed-area layers go in order: while the analysis keeps them up to the
  // newest frame, frames before the oldest layer held cannot get one again.
  AnalysisNeeds target = target_needs();
  target |= needs.analysis;
  if (gives_sums(target) && cube_.sums_newest() == newest) first = std::max(first, cube_.sums_oldest());
  return std::min(first, newest);
}

void Engine::reanalyse(std::int64_t n) {
  CubeSlot& slot = cube_.slot_to_reanalyse(n);
  if (slot.stands_in) {  // the frame before, again: it was just seen to
    FrameAnalyser::repeat(cube_.slot(n - 1).analysis, slot.analysis);
    if (gives_sums(slot.analysis.computed)) cube_.repeat_sums(n);
    return;
  }
  // Analysed again with everything it had as well: a field once computed stays, for every style.
  AnalysisNeeds needs = slot.analysis.computed;
  needs |= target_needs();
  const FrameAnalysis* previous = cube_.capacity() > 1 && cube_.holds(n - 1) ? &cube_.slot(n - 1).analysis : nullptr;
  // Without the frame before (gone from the cube), the cut found when the
  // frame came stays; with it, the same score is found again.
  const FrameAnalysis::CutSignature signature = slot.analysis.cut_signature;
  const float cut_score = slot.analysis.cut_score;
  const bool cut = slot.analysis.cut;
  // Not timed as stages: those are the live frames' costs.
  analyser_.analyse(slot.frame, needs, settings_of(n), previous, slot.analysis, sums_, nullptr);
  if (!previous && n > 0) {
    slot.analysis.cut_signature = signature;
    slot.analysis.cut_score = cut_score;
    slot.analysis.cut = cut;
  }
  if (gives_sums(needs)) cube_.add_sums(n, slot.analysis.width, slot.analysis.height, sums_);
}

void Engine::activate(std::size_t index) {
  Layer& layer = *layers_[index];
  Style& style = *layer.styles[layer.preparing];
  if (ended_.load(std::memory_order_acquire) && last_.load() >= 0) style.end_of_stream(last_.load());
  const std::size_t was = layer.active.load(std::memory_order_relaxed);
  if (keep_outgoing_) layer.outgoing.store(was, std::memory_order_release);
  layer.caught_up_from.store(layer.prepared_from, std::memory_order_release);  // before `active`: read after it
  layer.active.store(layer.preparing, std::memory_order_release);
  layer.preparing = kNoStyle;
  const double ms = static_cast<double>(steady_now_ns() - layer.requested_ns.load(std::memory_order_relaxed)) * 1e-6;
  std::lock_guard lock(switch_mutex_);
  switch_ms_[static_cast<std::size_t>(switch_count_) % kSwitchWindow] = ms;
  ++switch_count_;
  switch_max_ms_ = std::max(switch_max_ms_, ms);
}

bool Engine::advance_switches() {
  {
    std::lock_guard lock(params_mutex_);
    ingest_params_ = published_params_;
  }
  begin_switches();
  if (!preparing()) return false;
  const auto start = std::chrono::steady_clock::now();
  const std::int64_t newest = cube_.newest();
  const AnalysisNeeds target = target_needs();
  int frames = 0;
  bool left = false;
  for (std::size_t index = 0; index < layers_.size(); ++index) {
    Layer& layer = *layers_[index];
    if (layer.preparing == kNoStyle) continue;
    Style& style = *layer.styles[layer.preparing];
    if (newest >= 0 && layer.prepared_next < cube_.oldest()) {  // fell more than a cube behind: over again
      style.restart();
      layer.prepared_next = layer.prepared_from = catch_up_from(style);
    }
    // At least a frame a call, so every call brings the switch nearer.
    while (layer.prepared_next <= newest && frames < kSwitchChunkFrames &&
           (frames == 0 || std::chrono::steady_clock::now() - start < kSwitchChunkBudget)) {
      const std::int64_t n = layer.prepared_next++;
      if (!holds_analysis(n, target)) reanalyse(n);  // in order: its previous frame was just seen to
      style.ingest(cube_, n, ingest_params_);
      ++frames;
    }
    if (layer.prepared_next > newest) activate(index);
    else left = true;
  }
  return left;
}

Engine::SwitchSummary Engine::switch_summary() const {
  std::array<double, kSwitchWindow> ms;
  SwitchSummary summary;
  std::size_t count = 0;
  {
    std::lock_guard lock(switch_mutex_);
    summary.count = switch_count_;
    summary.superseded = switches_superseded_.load(std::memory_order_relaxed);
    summary.max_ms = switch_max_ms_;
    count = static_cast<std::size_t>(std::min<std::int64_t>(switch_count_, kSwitchWindow));
    std::copy_n(switch_ms_.begin(), count, ms.begin());
  }
  if (count == 0) return summary;
  std::sort(ms.begin(), ms.begin() + static_cast<std::ptrdiff_t>(count));
  summary.median_ms = count % 2 == 1 ? ms[count / 2] : 0.5 * (ms[count / 2 - 1] + ms[count / 2]);
  return summary;
}

void Engine::record(const capture::Frame& frame, std::int64_t n) {
  if (!recorder_) return;
  // Frames accepted and not yet written fill the recorder's queue (the one
  // being encoded counts too: the wait ends a frame early at worst). The
  // wait goes on while the encoder gets on; one that wrote nothing for
  // kRecorderWait is stuck, and the frame is offered (and lost) anyway.
  auto deadline = std::chrono::steady_clock::now() + kRecorderWait;
  capture::RecorderStats before = recorder_->stats();
  while (before.queued - before.written >= recorder_capacity_ && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(1ms);
    const std::int64_t written = before.written;
    before = recorder_->stats();
    if (before.written != written) deadline = std::chrono::steady_clock::now() + kRecorderWait;
  }
  if (std::string error = recorder_->write(frame); !error.empty()) {
    fail_recording(error);
    return;
  }
  if (recorder_->stats().dropped == before.dropped) return;
  std::lock_guard lock(hand_over_mutex_);
  if (gaps_count_ < kHandOver) gaps_[(gaps_head_ + gaps_count_++) % kHandOver] = n;
}

bool Engine::take_recording_gap(std::int64_t& frame) {
  std::lock_guard lock(hand_over_mutex_);
  if (gaps_count_ == 0) return false;
  frame = gaps_[gaps_head_];
  gaps_head_ = (gaps_head_ + 1) % kHandOver;
  --gaps_count_;
  return true;
}

void Engine::cuts_shown_through(double t) {
  const auto shown = static_cast<std::int64_t>(std::llround(t));
  std::lock_guard lock(hand_over_mutex_);
  while (cut_frames_count_ > 0 && cut_frames_[cut_frames_head_] <= shown) {
    CutSummary& c = cuts_shown_;
    if (c.recent_count == kRecentCuts) std::rotate(c.recent.begin(), c.recent.begin() + 1, c.recent.end());
    else ++c.recent_count;
    c.recent[c.recent_count - 1] = cut_frames_[cut_frames_head_];
    ++c.count;
    cut_frames_head_ = (cut_frames_head_ + 1) % kHandOver;
    --cut_frames_count_;
  }
}

bool Engine::take_stand_in(std::int64_t& frame) {
  std::lock_guard lock(hand_over_mutex_);
  if (stood_in_count_ == 0) return false;
  frame = stood_in_frames_[stood_in_head_];
  stood_in_head_ = (stood_in_head_ + 1) % kHandOver;
  --stood_in_count_;
  return true;
}

void Engine::follow_stand_ins(std::vector<std::int64_t> frames) {
  std::sort(frames.begin(), frames.end());
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  stand_ins_to_follow_ = std::move(frames);
  next_stand_in_ = 0;
}

void Engine::fill_recording_gaps(std::vector<std::int64_t> frames) {
  std::sort(frames.begin(), frames.end());
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  gaps_to_fill_ = std::move(frames);
  next_gap_ = 0;
}

void Engine::follow_quality(std::vector<QualityDecision> decisions) {
  std::stable_sort(decisions.begin(), decisions.end(),
                   [](const QualityDecision& a, const QualityDecision& b) { return a.frame < b.frame; });
  followed_ = std::move(decisions);
  next_followed_ = 0;
}

bool Engine::take_quality_decision(QualityDecision& out) {
  std::lock_guard lock(hand_over_mutex_);
  if (decisions_count_ == 0) return false;
  out = decisions_[decisions_head_];
  decisions_head_ = (decisions_head_ + 1) % kHandOver;
  --decisions_count_;
  return true;
}

int Engine::level_for(std::int64_t n) {
  while (next_followed_ < followed_.size() && followed_[next_followed_].frame <= n) {
    const int level = std::clamp(followed_[next_followed_++].level, 0, kQualityLevels - 1);
    if (level != applied_level_) quality_changes_.fetch_add(1, std::memory_order_relaxed);
    applied_level_ = level;
  }
  quality_level_.store(applied_level_, std::memory_order_relaxed);
  frame_level_[static_cast<std::size_t>(n % static_cast<std::int64_t>(frame_level_.size()))] =
      static_cast<std::uint8_t>(applied_level_);
  return applied_level_;
}

AnalysisSettings Engine::settings_of(std::int64_t n) const {
  const int level = frame_level_[static_cast<std::size_t>(n % static_cast<std::int64_t>(frame_level_.size()))];
  return at_quality(analysis_ids_.read(ingest_params_), level);
}

void Engine::observe_lateness(std::int64_t n, double lateness) {
  // A frame the capture queue dropped since the last one: as far behind as can be.
  if (const std::int64_t drops = queue_.dropped(); drops != drops_seen_) {
    drops_seen_ = drops;
    lateness = std::max(lateness, QualityController::kFarBehind);
  }
  const int level = quality_.observe(lateness);
  if (level == applied_level_) return;
  // The decision takes effect from the next frame; it is handed to the main
  // thread to be logged. Should the main thread not take them (the ring
  // full), the level stays until it can be told.
  std::lock_guard lock(hand_over_mutex_);
  if (decisions_count_ == kHandOver) return;
  decisions_[(decisions_head_ + decisions_count_++) % kHandOver] = {n + 1, level};
  applied_level_ = level;
  quality_changes_.fetch_add(1, std::memory_order_relaxed);
}

std::int64_t Engine::cube_index_of(const capture::Frame& frame) {
  if (frame.index < 0) return next_index_;
  if (!index_known_) {
    index_offset_ = frame.index - next_index_;
    index_known_ = true;
  }
  const std::int64_t n = frame.index - index_offset_;
  if (n >= next_index_ && n - next_index_ <= max_stand_ins()) return n;
  index_offset_ = frame.index - next_index_;
  time_base_restarts_.fetch_add(1, std::memory_order_relaxed);
  return next_index_;
}

std::int64_t Engine::max_stand_ins() const {
  const double fps = info_.fps > 0 && std::isfinite(info_.fps) ? std::min(info_.fps, 1000.0) : 25.0;
  return std::max<std::int64_t>(cube_.capacity(), static_cast<std::int64_t>(std::ceil(fps * kMostSkipped.count())));
}

void Engine::take(capture::Frame frame) {
  const std::int64_t n = cube_index_of(frame);
  while (next_index_ < n && stand_in()) {
  }
  if (next_index_ < n) index_offset_ = frame.index - next_index_;  // nothing to stand in: never after frame 0
  // Replaying a live run from the clip: a frame live stood in for is stood
  // in for here too, and the source's own frame left out, as live's capture
  // queue left it out (follow_stand_ins).
  while (next_stand_in_ < stand_ins_to_follow_.size() && stand_ins_to_follow_[next_stand_in_] < next_index_) ++next_stand_in_;
  if (next_stand_in_ < stand_ins_to_follow_.size() && stand_ins_to_follow_[next_stand_in_] == next_index_ && stand_in())
    return;
  store(std::move(frame), false);
}

bool Engine::stand_in() {
  if (next_index_ == 0 || !cube_.holds(next_index_ - 1)) return false;
  capture::Frame before = cube_.slot(next_index_ - 1).frame;  // shares its pixels
  stood_in_.fetch_add(1, std::memory_order_relaxed);
  if (running_.load(std::memory_order_relaxed)) {  // live: the main thread logs it (a stand_in line)
    std::lock_guard lock(hand_over_mutex_);
    if (stood_in_count_ < kHandOver) stood_in_frames_[(stood_in_head_ + stood_in_count_++) % kHandOver] = next_index_;
  }
  store(std::move(before), true);
  return true;
}

void Engine::store(capture::Frame frame, bool stands_in) {
  const std::int64_t n = next_index_++;
  const std::int64_t captured_ns = frame.capture_time_ns;
  // A stand-in is not recorded: the recording's indices show the gap, and
  // a replay stands in the same frame.
  if (!stands_in) record(frame, n);
  {
    std::lock_guard lock(params_mutex_);
    ingest_params_ = published_params_;
  }
  begin_switches();
  // While a switch is prepared, a frame is analysed for the styles being
  // prepared as well, once the frame before it is (flow and summed-area
  // layers go in order); until then the catch-up analyses it again later.
  const bool has_previous = n > 0 && cube_.capacity() > 1 && cube_.holds(n - 1);
  const AnalysisNeeds target = target_needs();
  const AnalysisNeeds needs = !has_previous || holds_analysis(n - 1, target) ? target : current_needs();
  const int level = level_for(n);
  CubeSlot& slot = cube_.prepare(n, std::move(frame), stands_in && has_previous);
  slot.quality_level = level;
  if (slot.stands_in) {
    // The frame before, again, without motion: what it has, this one has
    // (not timed as a stage: the stages are the real frames' costs).
    FrameAnalyser::repeat(cube_.slot(n - 1).analysis, slot.analysis);
    if (gives_sums(slot.analysis.computed)) cube_.repeat_sums(n);
  } else {
    ScopedStage timer(times_, Stage::analysis);
    const FrameAnalysis* previous = has_previous ? &cube_.slot(n - 1).analysis : nullptr;
    analyser_.analyse(slot.frame, needs, settings_of(n), previous, slot.analysis, sums_, &times_);
    if (gives_sums(needs)) {
      ScopedStage sat(times_, Stage::sat);
      cube_.add_sums(n, slot.analysis.width, slot.analysis.height, sums_);
    }
  }
  if (slot.analysis.cut) {  // found once, here (a reanalysis finds it again): to be counted when shown
    std::lock_guard lock(hand_over_mutex_);
    if (cut_frames_count_ < kHandOver) cut_frames_[(cut_frames_head_ + cut_frames_count_++) % kHandOver] = n;
  }
  // Styles ingest n after its analysis, its cut included, is in the cube:
  // L frames before n is shown, a style knows a shot begins there.
  cube_.publish(n);
  ScopedStage timer(times_, Stage::ingest);
  for_each_ingesting([&](Style& style) { style.ingest(cube_, n, ingest_params_); });
  // A style being prepared that has caught up to this frame takes it too, and is ready.
  for (std::size_t index = 0; index < layers_.size(); ++index) {
    Layer& layer = *layers_[index];
    if (layer.preparing == kNoStyle || layer.prepared_next != n || !holds_analysis(n, target)) continue;
    layer.styles[layer.preparing]->ingest(cube_, n, ingest_params_);
    layer.prepared_next = n + 1;
    activate(index);
  }
  ingested_.store(n, std::memory_order_release);
  if (!stands_in && quality_mode_ == QualityMode::automatic && running_.load(std::memory_order_relaxed)) {
    const double fps = info_.fps > 0 && std::isfinite(info_.fps) ? info_.fps : 25.0;
    const double age_ns = captured_ns > 0 ? static_cast<double>(steady_now_ns() - captured_ns) : 0.0;
    observe_lateness(n, age_ns * fps * 1e-9);
  }
}

void Engine::finish(std::int64_t last) {
  if (last >= 0) for_each_ingesting([&](Style& style) { style.end_of_stream(last); });
  last_.store(last, std::memory_order_release);
  ended_.store(true, std::memory_order_release);
}

std::int64_t Engine::step_until(std::int64_t target) {
  while (cube_.newest() < target && !ended()) {
    // A frame the live run's recording lacks: the frame before it stands in.
    while (next_gap_ < gaps_to_fill_.size() && gaps_to_fill_[next_gap_] < next_index_) ++next_gap_;
    if (next_gap_ < gaps_to_fill_.size() && gaps_to_fill_[next_gap_] == next_index_ && next_index_ > 0 &&
        cube_.holds(next_index_ - 1)) {
      ++next_gap_;
      ++gaps_filled_;
      stand_in();
      continue;
    }
    update_camera_controls();
    capture::NextResult result;
    {
      ScopedStage timer(times_, Stage::capture);
      result = source_->next(10s);
    }
    switch (result.status) {
      case capture::NextStatus::frame:
        frames_in_.fetch_add(1);
        take(std::move(result.frame));
        break;
      case capture::NextStatus::timeout:
        break;
      case capture::NextStatus::end:
        finish(next_index_ - 1);
        break;
      case capture::NextStatus::error:
        fail(result.message);
        finish(next_index_ - 1);
        break;
    }
  }
  // The second stream keeps step with the first, frame for frame.
  while (second_source_ && !second_ended_ && second_cube_.newest() < cube_.newest()) {
    capture::NextResult result = second_source_->next(10s);
    if (result.status == capture::NextStatus::frame) {
      take_second(std::move(result.frame));
    } else if (result.status != capture::NextStatus::timeout) {
      if (result.status == capture::NextStatus::error) {
        std::lock_guard lock(error_mutex_);
        second_error_ = result.message;
      }
      second_ended_ = true;
    }
  }
  return cube_.newest();
}

}  // namespace cubism::live
