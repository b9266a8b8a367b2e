// Clip transport: see clip_transport.hpp.
#include "capture/clip_transport.hpp"

#include <algorithm>
#include <cmath>
#include <string_view>
#include <utility>

namespace cubism::capture {

LoopRange loop_range(const TransportState& state, std::int64_t clip_frames) {
  const double last_frame = static_cast<double>(std::max<std::int64_t>(clip_frames, 1) - 1);
  auto frame_at = [&](double fraction) {
    const double f = std::isfinite(fraction) ? std::clamp(fraction, 0.0, 1.0) : 0.0;
    return static_cast<std::int64_t>(std::llround(f * last_frame));
  };
  LoopRange loop{frame_at(state.loop_in), frame_at(state.loop_out)};
  if (loop.last < loop.first) std::swap(loop.first, loop.last);
  return loop;
}

double wrap_into(double position, const LoopRange& loop) {
  const double first = static_cast<double>(loop.first);
  const double length = static_cast<double>(loop.length());
  if (!std::isfinite(position)) return first;
  if (position >= first && position < first + length) return position;
  double offset = std::fmod(position - first, length);
  if (offset < 0.0) offset += length;
  if (!(offset >= 0.0 && offset < length)) offset = 0.0;  // rounding at the loop's end
  return first + offset;
}

std::int64_t shown_frame(const TransportState& state, std::int64_t clip_frames) {
  const LoopRange loop = loop_range(state, clip_frames);
  const double position = wrap_into(state.position, loop);
  return std::clamp(static_cast<std::int64_t>(std::floor(position)), loop.first, loop.last);
}

TransportState advanced(const TransportState& state, std::int64_t clip_frames) {
  TransportState next = state;
  if (state.playing) next.position = wrap_into(state.position + state.speed, loop_range(state, clip_frames));
  return next;
}

void ClipTransport::request(const TransportRequest& request) {
  std::lock_guard lock(mutex_);
  requested_ = request;
  requested_yet_ = true;
}

bool ClipTransport::take_decision(TransportDecision& out) {
  std::lock_guard lock(mutex_);
  if (decisions_count_ == 0) return false;
  out = decisions_[decisions_head_];
  decisions_head_ = (decisions_head_ + 1) % kHandOver;
  --decisions_count_;
  return true;
}

void ClipTransport::follow(std::vector<TransportDecision> decisions) {
  std::lock_guard lock(mutex_);
  followed_ = std::move(decisions);
  next_followed_ = 0;
  following_ = true;
}

bool ClipTransport::following() const {
  std::lock_guard lock(mutex_);
  return following_;
}

void ClipTransport::set_cue_points(const std::vector<double>& positions) {
  std::lock_guard lock(mutex_);
  for (std::size_t i = 0; i < positions.size() && i < static_cast<std::size_t>(kCues); ++i)
    if (std::isfinite(positions[i])) cues_[i] = std::max(0.0, positions[i]), cue_set_[i] = true;
}

std::int64_t ClipTransport::clip_frames() const {
  std::lock_guard lock(mutex_);
  return clip_frames_;
}

void ClipTransport::set_clip_frames(std::int64_t frames) {
  std::lock_guard lock(mutex_);
  clip_frames_ = frames;
}

std::int64_t ClipTransport::changes() const {
  std::lock_guard lock(mutex_);
  return changes_;
}

bool ClipTransport::take_request(std::int64_t clip_frames) {
  const TransportRequest& r = requested_;
  TransportRequest& was = taken_;
  const TransportState before = state_;
  state_.playing = r.playing;
  state_.speed = std::isfinite(r.speed) ? std::clamp(r.speed, -2.0, 2.0) : 0.0;
  state_.loop_in = r.loop_in;
  state_.loop_out = r.loop_out;
  const LoopRange loop = loop_range(state_, clip_frames);
  auto cue = [](int index) { return index >= 0 && index < kCues; };
  if (r.cue_sets != was.cue_sets && cue(r.set_cue)) {
    cues_[static_cast<std::size_t>(r.set_cue)] = state_.position;
    cue_set_[static_cast<std::size_t>(r.set_cue)] = true;
  }
  if (r.seeks != was.seeks && std::isfinite(r.seek_to))
    state_.position = std::clamp(r.seek_to, 0.0, 1.0) * static_cast<double>(std::max<std::int64_t>(clip_frames, 1) - 1);
  if (r.restarts != was.restarts)
    state_.position = static_cast<double>(state_.speed < 0.0 ? loop.last : loop.first);
  if (r.jumps != was.jumps && cue(r.jump_cue) && cue_set_[static_cast<std::size_t>(r.jump_cue)])
    state_.position = cues_[static_cast<std::size_t>(r.jump_cue)];
  state_.position = wrap_into(state_.position, loop);
  taken_ = r;
  return !(state_ == before);
}

TransportState ClipTransport::play(std::int64_t n, std::int64_t clip_frames) {
  std::lock_guard lock(mutex_);
  if (following_) {
    bool changed = false;
    while (next_followed_ < followed_.size() && followed_[next_followed_].frame <= n) {
      state_ = followed_[next_followed_++].state;
      changed = true;
    }
    changes_ += changed;
  } else if (requested_yet_) {
    const bool changed = take_request(clip_frames);
    if (changed || n == 0) {
      // A full hand-over ring drops its oldest: the main thread takes them every frame.
      if (decisions_count_ == kHandOver) decisions_head_ = (decisions_head_ + 1) % kHandOver, --decisions_count_;
      decisions_[(decisions_head_ + decisions_count_) % kHandOver] = {n, state_};
      ++decisions_count_;
      changes_ += changed;
    }
  }
  const TransportState shown = state_;
  state_ = advanced(state_, clip_frames);
  return shown;
}

TransportSource::TransportSource(std::unique_ptr<FrameSource> clip, std::shared_ptr<ClipTransport> transport,
                                 bool paced, std::int64_t memory_limit)
    : clip_(std::move(clip)), transport_(std::move(transport)), paced_(paced), memory_limit_(memory_limit) {}

std::string TransportSource::open() {
  info_ = clip_->describe();
  const std::string name = info_.uri;
  if (info_.times == FrameTimes::recorded)
    return name + ": a recording replays its own times; --transport plays clips only";
  const std::string_view uri(name);
  if (info_.frame_count < 0 && (uri.starts_with("synth:") || uri.starts_with("v4l2:") || uri.starts_with("libcamera:")))
    return name + ": --transport plays a clip (a file, or synth:NAME?frames=N), not an endless input";
  const std::int64_t frame_bytes = std::int64_t{info_.width} * info_.height * 3;
  if (info_.frame_count > 0 && frame_bytes > 0 && info_.frame_count > memory_limit_ / frame_bytes)
    return name + ": too long for --transport (decoded whole, its " + std::to_string(info_.frame_count) +
           " frames need more than " + std::to_string(memory_limit_ >> 20) + " MiB)";
  frames_.clear();
  memory_bytes_ = 0;
  for (;;) {
    NextResult result = clip_->next(std::chrono::milliseconds(1000));
    if (result.status == NextStatus::timeout) continue;
    if (result.status == NextStatus::end) break;
    if (result.status == NextStatus::error) return name + ": " + result.message;
    memory_bytes_ += static_cast<std::int64_t>(result.frame.width) * result.frame.height * 3;
    if (memory_bytes_ > memory_limit_)
      return name + ": too long for --transport (decoded whole, its frames need more than " +
             std::to_string(memory_limit_ >> 20) + " MiB; " + std::to_string(frames_.size()) + " frames fit)";
    frames_.push_back(std::move(result.frame.pixels));
  }
  clip_->close();
  if (frames_.empty()) return name + ": no frames";
  info_.frame_count = -1;  // the play clock runs as long as the show
  info_.times = FrameTimes::clock;
  info_.times_file.clear();
  frame_ns_ = static_cast<std::int64_t>(std::llround(1e9 / (info_.fps > 0 ? info_.fps : 25.0)));
  pacer_.reset(info_.fps);
  next_ = 0;
  transport_->set_clip_frames(clip_frames());
  return "";
}

NextResult TransportSource::next(std::chrono::milliseconds timeout) {
  NextResult result;
  if (frames_.empty()) {
    result.status = NextStatus::end;
    return result;
  }
  if (paced_ && !pacer_.wait(next_, timeout)) {
    result.status = NextStatus::timeout;
    return result;
  }
  const TransportState state = transport_->play(next_, clip_frames());
  const auto& pixels = frames_[static_cast<std::size_t>(shown_frame(state, clip_frames()))];
  result.status = NextStatus::frame;
  result.frame.index = next_;
  result.frame.capture_time_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch()).count();
  result.frame.pts_ns = next_ * frame_ns_;
  result.frame.width = pixels->width;
  result.frame.height = pixels->height;
  result.frame.pixels = pixels;
  ++next_;
  return result;
}

void TransportSource::close() { frames_.clear(); }

}  // namespace cubism::capture
