// Cubist shards (Video Cubism section 3.2.2): lines swept through the cube
// (a shard set, live/shard_set.hpp) cut each output frame into convex
// shards (live/arrangement.hpp); swept ellipses lie on top. Each shard
// shows the video about its own centroid, zoomed and shifted in time by
// its own stable perturbation and, optionally, by its distance to the
// set's focus line; the shards on one side of that line may show a second
// stream (the video blurred, or the second input); a second texture and
// outlines are optional.
//
// A shard is named by which side of every line its centroid lies on, so
// its perturbation stays with it while the lines move. A controller may
// hold one endpoint of a line (shards.handle_*: an XY pad, two knobs).
// With shards.follow_flow a line also moves with the optical flow along it
// since its last keyframe, weighted by gradient magnitude, so it follows
// the strong edge it lies on.
//
// The perturbations are drawn from the seed (--seed, and `shards.seed`
// read at slice: live/stable_random.hpp `reseeded`), so a new shards.seed
// (the `reseed` action) redraws every shard's zoom and time at once; the
// lines stay where the set puts them.
//
// Shot cuts (FrameAnalysis::cut): a shard's time stays in the shot of the
// frame shown, so at a cut every shard changes shot at once, at the cut's
// frame: no shard shows the new shot early nor lingers in the old one.
//
// Threads: ingest (analysis thread) keeps a coarse grid of each frame's
// edge-weighted flow and which frames begin a shot, under a lock that slice
// takes to read them.
//
// The set is given on the main thread (set_shards, also through editing())
// and read by slice on the same thread.
#pragma once

#include <array>
#include <cstdint>
#include <mutex>
#include <vector>

#include "live/arrangement.hpp"
#include "live/shard_set.hpp"
#include "live/style.hpp"

namespace cubism::live {

class ShardsStyle final : public Style, public ShardSetEditing {
 public:
  explicit ShardsStyle(std::uint64_t seed);

  std::string_view name() const override { return "shards"; }
  std::string_view description() const override { return "Cubist shards"; }
  void declare(ParamSet& params) override;
  StyleNeeds needs(const ParamSnapshot& params) const override;
  // shards.time_offset (a shard reads t + offset) and shards.time_by_distance
  // (per output width from the focus line: at most the output's diagonal).
  void time_controls(const ParamSet& params, double output_aspect, std::vector<TimeControl>& out) const override;
  void ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) override;
  void restart() override;
  void slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const override;
  ShardSetEditing* editing() override { return this; }

  void set_shards(ShardSet set) override { set_ = std::move(set); }
  const ShardSet& shards() const override { return set_; }
  // The arrangement the last slice drew (tests).
  const Arrangement& arrangement() const { return arrangement_; }
  // Line i at output time t as slice draws it: keyed, held by a handle, moved by the flow.
  LineKey line_at(std::size_t i, double t, const ParamSnapshot& params, const SliceContext& context) const;

 private:
  std::uint64_t seed_;
  ParamId zoom_ = -1, zoom_spread_ = -1, time_offset_ = -1, time_offset_spread_ = -1, zoom_by_distance_ = -1, time_by_distance_ = -1;
  ParamId handle_line_ = -1, handle_end_ = -1, handle_x_ = -1, handle_y_ = -1;
  ParamId side_ = -1, side_stream_ = -1, blur_ = -1, texture_ = -1, texture_strength_ = -1, outline_ = -1;
  ShardSet set_ = ShardSet::example();
  mutable Arrangement arrangement_;  // scratch, reused
  mutable std::vector<ArrangementLine> lines_;
  ParamId follow_flow_ = -1, seed_param_ = -1;

  // Edge-weighted mean flow of a frame on a coarse grid, output space per
  // frame (from the frame before), in a ring by frame.
  static constexpr int kFlowX = 16, kFlowY = 12;
  struct FlowGrid {
    std::int64_t frame = -1;
    std::array<glm::vec2, kFlowX * kFlowY> cells{};
  };
  glm::vec2 flow_at(const FlowGrid& grid, glm::dvec2 p) const;
  mutable std::mutex flow_mutex_;
  std::vector<FlowGrid> flow_;
  // By frame, in a ring as flow_: the frame's index once ingested, negated
  // (-n - 2) where frame n begins a new shot; -1 never ingested.
  std::vector<std::int64_t> shots_;
  // The frames of the shot that holds frame `shown`, within [from, to] (both
  // held): [first, last]. Under flow_mutex_.
  std::pair<std::int64_t, std::int64_t> shot_around(std::int64_t shown, std::int64_t from, std::int64_t to) const;
};

}  // namespace cubism::live
