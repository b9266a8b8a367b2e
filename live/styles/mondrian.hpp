// Mondrian (Video Cubism section 3.3), live: the sliding cube cut by a
// space-time kd-tree into cells of equal importance, each a flat rectangle
// of its mean colour between black lines.
//
// The timeline is cut into blocks of B = L - ceil(fade / 2) frames (at
// least 1). When a block's last frame arrives, it is split recursively by
// axis-aligned planes (x, y or t) placed from the 3D summed-area table so
// that every leaf holds the same importance (`mondrian.importance_blend`);
// `mondrian.aspect` splits the longest side (time counted at
// `mondrian.time_scale` analysis pixels a frame) and keeps each split out of
// the outer aspect/4 of it, so no cell is more than 4 / aspect times longer
// than its shortest side (or the block's own ratio, if that is larger). A
// block first tries the previous block's planes, node by node, and keeps
// each one (on the axis it would choose) whose share of the importance is
// within `mondrian.stability` of its target (a leaf may then drift by up to
// about 2 x stability per level below it), so on a calm scene the cells live
// across blocks, and a new `mondrian.cells` keeps most of the old cuts. `mondrian.jitter` moves the
// upper splits off the middle at random (by the seed), and the leaf counts
// follow, so leaves still hold equal importance. The seed is --seed's, and
// `mondrian.seed` read at ingest (live/stable_random.hpp `reseeded`): a
// block built with a seed other than the last block's keeps none of its
// planes, so a new seed (the `reseed` action) recuts the next block afresh
// (with the jitter at 0 the cuts have no randomness: only that recut shows).
//
// Every leaf fades in over `mondrian.fade` frames centred on its first
// frame, drawn over the leaf it replaces (which needs no fade-out: what is
// over it covers it), so at a block boundary or a time split inside a block
// old and new cells crossfade; the block length leaves the look-ahead this
// needs. Each leaf is drawn as its rectangle, exactly partitioned into an
// inset of its colour and a frame of black, so crossfades mix whole
// pictures.
//
// Threads: ingest (analysis thread) builds blocks and swaps a finished one
// in under the lock; slice (main thread) reads under the same lock.
#pragma once

#include <cstdint>
#include <mutex>
#include <vector>

#include <glm/vec3.hpp>

#include "live/style.hpp"

namespace cubism::live {

struct MondrianLeaf {
  CubeBox box;             // analysis pixels, frames t0..t1
  glm::vec3 colour{0};     // 0..255, the mean over the box
  std::uint32_t order = 0;  // in the tree (pre-order): the drawing order among leaves of one first frame
};

struct MondrianBlock {
  std::int64_t start = 0, end = 0;  // frames [start, end]
  int width = 1, height = 1;        // analysis pixels of its frames
  std::vector<MondrianLeaf> leaves;  // by first frame, then tree order
  // The splits, in pre-order, for the next block to try again.
  struct Node {
    int count = 1;     // leaves below
    int axis = -1;     // 0 x, 1 y, 2 t; -1 a leaf
    int position = 0;  // x or y in analysis pixels; t as frames after the block's start
    int low = -1, high = -1;  // children's indices
  };
  std::vector<Node> nodes;
};

class MondrianStyle final : public Style {
 public:
  explicit MondrianStyle(std::uint64_t seed);

  std::string_view name() const override { return "mondrian"; }
  std::string_view description() const override { return "Mondrian: a kd-tree of the cube into cells of equal importance"; }
  void declare(ParamSet& params) override;
  StyleNeeds needs(const ParamSnapshot& params) const override;
  void time_controls(const ParamSet& params, double output_aspect, std::vector<TimeControl>& out) const override;
  void ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) override;
  void end_of_stream(std::int64_t last) override;
  void restart() override;
  void slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const override;

  // The tree's settings, read from parameters at ingest.
  struct TreeSettings {
    int cells = 64;
    double blend = 0.5, aspect = 0.6, time_scale = 2.0, stability = 0.05, jitter = 0.0;
  };
  // Splits the block [start, end] of the cube (its whole frame) into
  // settings.cells leaves, into `out` (its vectors reused); `previous` (or
  // null) is the block whose planes to keep.
  static void build(const VideoCube& cube, std::int64_t start, std::int64_t end, const TreeSettings& settings,
                    std::uint64_t seed, const MondrianBlock* previous, MondrianBlock& out);

  // Tests: copies of the blocks held.
  std::vector<MondrianBlock> blocks() const;
  std::size_t drawn() const { return drawn_; }

 private:
  TreeSettings settings(const ParamSnapshot& params) const;
  void build_block(const VideoCube& cube, std::int64_t end, const TreeSettings& tree, std::uint64_t seed);

  std::uint64_t seed_;
  ParamId cells_ = -1, blend_ = -1, aspect_ = -1, time_scale_ = -1, stability_ = -1, jitter_ = -1;
  ParamId fade_ = -1, line_width_ = -1, saturation_ = -1, palette_ = -1, seed_param_ = -1;

  mutable std::mutex mutex_;
  // The blocks held, a ring in time order: blocks_[(first_ + i) % size],
  // i < count_; a new block replaces the oldest once the ring is full (it
  // holds more than any output time reaches back).
  std::vector<MondrianBlock> blocks_;
  std::size_t first_ = 0, count_ = 0;
  MondrianBlock building_;  // the block being built, outside the lock; swapped into the ring
  std::int64_t next_start_ = -1;      // first frame of the block being gathered
  std::int64_t stream_first_ = -1;    // first frame of the stream: its leaves need no fade-in
  int lookahead_ = 0, capacity_ = 1;
  const VideoCube* cube_ = nullptr;  // the last ingest's, for the block end_of_stream closes
  TreeSettings last_settings_;       // the last ingest's, likewise
  std::uint64_t last_seed_ = 0;      // its seed (reseeded), likewise
  std::uint64_t built_seed_ = 0;     // the seed the newest block was built with
  mutable std::size_t drawn_ = 0;
};

}  // namespace cubism::live
