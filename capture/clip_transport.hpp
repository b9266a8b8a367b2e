// Clip transport for a file input (`--transport`): play, pause, restart,
// speed from -2 to 2 (reverse included), loop in and out points, cue points
// (set, jump) and scrub. The clip is decoded whole into memory when it is
// opened (within kTransportMemoryLimit), so every frame, in either
// direction, is at hand at once: reverse and jumps cost nothing, and no
// seek lands on a keyframe that is not the frame asked for.
//
// Under transport the cube's time base is the play clock (docs/architecture.md,
// "Time"): cube frame n is clip frame floor(p_n), where p_n is the play
// position, p_{n+1} = p_n + speed while playing (p stays while paused),
// wrapping within the loop points. At a speed below 1 a clip frame is
// repeated (0.5: each stands for two cube frames), above 1 clip frames are
// skipped; no frame is blended, so every cube frame is one the clip holds.
// Frames enter the cube in the order played, numbered 0, 1, 2, ... without gaps.
//
// Deterministic from the controls per cube frame: the state a frame plays
// with changes only at a frame boundary, and each change is a decision
// "from cube frame n, the state is S" (the whole state, the position
// included). Live, the controls' requests are taken at the next frame the
// source delivers and the decision is handed to the main thread, which logs
// it; render follows the logged decisions at their frames, so it plays
// exactly the frames live played.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "capture/frame_source.hpp"
#include "capture/pacer.hpp"

namespace cubism::capture {

// What a cube frame is played with.
struct TransportState {
  bool playing = true;
  double speed = 1.0;    // clip frames a cube frame, -2 .. 2 (negative: reverse)
  double loop_in = 0.0;  // the loop's first frame, as a fraction of the clip (0 .. 1)
  double loop_out = 1.0; // its last frame, likewise (swapped with loop_in when below it)
  double position = 0.0; // the play position in clip frames, within the loop
  bool operator==(const TransportState&) const = default;
};

// From cube frame `frame` on, the transport plays with `state` (its position: frame's).
struct TransportDecision {
  std::int64_t frame = 0;
  TransportState state;
};

// The first and last clip frame of the loop (inclusive), for a clip of `clip_frames` (at least 1).
struct LoopRange {
  std::int64_t first = 0, last = 0;
  std::int64_t length() const { return last - first + 1; }
};
LoopRange loop_range(const TransportState& state, std::int64_t clip_frames);
// `position` brought into the loop by whole loop lengths.
double wrap_into(double position, const LoopRange& loop);
// The clip frame `state` shows: floor(position), within the loop.
std::int64_t shown_frame(const TransportState& state, std::int64_t clip_frames);
// The state of the next cube frame: position + speed (wrapped) while playing.
TransportState advanced(const TransportState& state, std::int64_t clip_frames);

// What the controls ask for: the transport.* parameters' values and the
// momentary commands, each counted so a command is seen once. A count that
// moved since the last request taken means: do it (with the latest argument).
struct TransportRequest {
  bool playing = true;
  double speed = 1.0;
  double loop_in = 0.0, loop_out = 1.0;
  std::uint64_t seeks = 0;    // scrub: to seek_to (a fraction of the clip)
  double seek_to = 0.0;
  std::uint64_t restarts = 0; // to the loop's start (its end when playing in reverse)
  std::uint64_t cue_sets = 0; // cue point `set_cue` := the play position
  int set_cue = 0;
  std::uint64_t jumps = 0;    // to cue point `jump_cue` (one never set: nothing)
  int jump_cue = 0;
};

// The transport state shared by the controls (main thread) and the source
// (its capture thread, or render's ingest). Thread-safe; no allocation after
// follow().
class ClipTransport {
 public:
  static constexpr int kCues = 8;  // cue points 0 .. 7

  // Main thread (live): what the controls ask for now; taken at the next frame played.
  void request(const TransportRequest& request);
  // Main thread (live): the next decision made, once each, in frame order;
  // false when none waits (kept kHandOver deep: the main thread takes them every frame).
  bool take_decision(TransportDecision& out);
  // Before the first frame (render): play by these decisions (in frame
  // order) and ignore requests.
  void follow(std::vector<TransportDecision> decisions);
  bool following() const;
  // Before the first frame (live; a deck's `cues`): cue points 0, 1, ... set
  // at these clip positions (clip frames; those past kCues left out), as
  // cue_point would set them.
  void set_cue_points(const std::vector<double>& positions);
  // The clip's frames, once a TransportSource opened it (0 before).
  std::int64_t clip_frames() const;
  void set_clip_frames(std::int64_t frames);

  // Source side: the state cube frame n plays with (n counts 0, 1, 2, ...):
  // the decisions followed up to n, or the requests taken (a decision when
  // they change anything, and always at frame 0). Then steps the clock on.
  TransportState play(std::int64_t n, std::int64_t clip_frames);

  // Any thread: decisions made (live) or followed (render) so far.
  std::int64_t changes() const;

 private:
  // With mutex_ held: the request's differences from the last one taken, applied to state_.
  bool take_request(std::int64_t clip_frames);

  static constexpr std::size_t kHandOver = 256;
  mutable std::mutex mutex_;
  TransportRequest requested_, taken_;
  bool requested_yet_ = false;
  TransportState state_;
  std::array<double, kCues> cues_{};
  std::array<bool, kCues> cue_set_{};
  std::array<TransportDecision, kHandOver> decisions_{};
  std::size_t decisions_head_ = 0, decisions_count_ = 0;
  std::vector<TransportDecision> followed_;
  std::size_t next_followed_ = 0;
  bool following_ = false;
  std::int64_t changes_ = 0;
  std::int64_t clip_frames_ = 0;
};

// The most memory a clip decoded whole may take (RGB, 3 bytes a pixel).
inline constexpr std::int64_t kTransportMemoryLimit = std::int64_t{2} << 30;  // 2 GiB

// A FrameSource that plays a clip through a ClipTransport: open() decodes
// the clip whole (from `clip`, open already, unpaced, not looping), then
// next() delivers cube frame n, n = 0, 1, ..., endlessly: the clip frame
// the transport's state shows, paced at the clip's rate when `paced`.
// Frame::index is n and pts_ns n frames of the clip's rate (the play
// clock); the pixels are the decoded frame's, shared, never copied.
class TransportSource final : public FrameSource {
 public:
  TransportSource(std::unique_ptr<FrameSource> clip, std::shared_ptr<ClipTransport> transport, bool paced,
                  std::int64_t memory_limit = kTransportMemoryLimit);
  // Decodes the clip whole. One line naming the clip when it fails, has no
  // frame, replays a recording's own times, or needs more than the memory limit.
  std::string open() override;
  NextResult next(std::chrono::milliseconds timeout) override;
  void close() override;
  // The clip's, endless (frame_count -1), numbered by the clock.
  SourceInfo describe() const override { return info_; }
  std::int64_t clip_frames() const { return static_cast<std::int64_t>(frames_.size()); }
  std::int64_t memory_bytes() const { return memory_bytes_; }

 private:
  std::unique_ptr<FrameSource> clip_;
  std::shared_ptr<ClipTransport> transport_;
  bool paced_;
  std::int64_t memory_limit_;
  std::int64_t memory_bytes_ = 0;
  SourceInfo info_;
  std::vector<std::shared_ptr<const PixelBuffer>> frames_;
  Pacer pacer_;
  std::int64_t next_ = 0;
  std::int64_t frame_ns_ = 40'000'000;
};

}  // namespace cubism::capture
