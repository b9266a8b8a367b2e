// Mondrian (Video Cubism section 3.3), live: the sliding cube cut by a
// space-time kd-tree into cells of equal importance, each a flat rectangle
// of its colour between black lines.
//
// Cells are space-time boxes with lives of their own. The tree cuts the
// frame (x, y); its leaves are cells, and each cell's time extent is its
// life: the tree is cut in time where a leaf changes. At every ingested
// frame n each leaf's share of the importance over the last few frames
// (`mondrian.importance_blend`, within the shot) is set against its target,
// 1 / `mondrian.cells` of the whole; with the hysteresis h =
// `mondrian.stability`:
// - a leaf over 1 + h times its target splits in two (at its balance, on its
//   longest side when `mondrian.aspect` > 0, x and y in turn when 0),
// - two sibling leaves under 1 - h together merge into their parent,
// - two sibling leaves whose balance is off by more than h move their cut,
// - while there are fewer leaves than `mondrian.cells` a leaf over its
//   target may split, and while there are more two under it may merge, so a
//   new cell count moves the tree there a few cells a frame, keeping the
//   other cuts,
// - a cell older than its longest life (4 / aspect times its side, a frame
//   counted `mondrian.time_scale` analysis pixels) is renewed, so no box is
//   longer in time than the aspect allows.
// The most urgent changes go first, at most about a sixteenth of the cells
// a frame (and none to a cell younger than its fade), so at any frame only
// a few cells change. The old cell ends at n - 1, the new ones begin at n.
// `mondrian.aspect` keeps every cut out of the outer aspect/4 of the side.
//
// A fresh tree (the stream's first frame, a catch-up, a new seed, a shot
// cut) splits the frame at once into `mondrian.cells` leaves of equal
// importance; `mondrian.jitter` moves its upper cuts off the middle at
// random (by the seed: --seed's, and `mondrian.seed` read at ingest, see
// live/stable_random.hpp `reseeded`). A new seed crossfades to a fresh tree.
// At a cut (FrameAnalysis::cut) every cell ends at n - 1 and is gone from
// n, and the new shot's cells are there, whole, from n.
//
// Every other new cell fades in over `mondrian.fade` frames centred on its
// first frame, drawn over the cells it replaces, which stay until it covers
// them; the look-ahead L = ceil(fade / 2) + 1 leaves the time this needs.
// Each cell is drawn as its rectangle, exactly partitioned into an inset of
// its colour and a frame of black, so crossfades mix whole pictures.
//
// Colour (`mondrian.colour`): mean, the cell's mean colour over its box as
// far as the slice may see (frames t0 .. min(t1, floor(t) + L)); follow, the
// mean colour of its rectangle around the slice time (over the frames within
// kFollowReach (at most L - 1) of floor(t) and of floor(t) + 1, linearly
// between them), the video low-passed within the cell and a little in
// time. Both are kept per frame at ingest, so slice() is a function of t
// alone.
//
// Threads: ingest (analysis thread) changes the cells under the lock; slice
// (main thread) reads under the same lock.
#pragma once

#include <cstdint>
#include <limits>
#include <mutex>
#include <vector>

#include <glm/vec3.hpp>

#include "live/style.hpp"

namespace cubism::live {

struct MondrianCell {
  static constexpr std::int64_t kOpen = std::numeric_limits<std::int64_t>::max();
  CubeBox box;                 // analysis pixels; frames t0 .. t1 of its life (t1 kOpen while it lives)
  int width = 1, height = 1;   // analysis pixels of its frames
  std::uint64_t id = 0;        // creation order, the drawing order
  bool hard_start = false;     // begins a shot or the stream: whole at once, no fade in
  std::int64_t shot_end = kOpen;  // the next shot's first frame: not drawn from there on
  // Kept per frame f (at f % size): the mean over frames t0..f, and the
  // rectangle's mean at f (0..255).
  struct Colours {
    std::int64_t frame = -1;
    glm::vec3 mean{0}, now{0};
  };
  std::vector<Colours> colours;
  glm::dvec3 sum{0};  // colour summed over t0..newest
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
  void restart() override;
  void slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const override;

  // The tree's settings, read from parameters at ingest.
  struct TreeSettings {
    int cells = 64;
    double blend = 0.7, aspect = 0.6, time_scale = 2.0, stability = 0.3, jitter = 0.0;
  };
  // A fresh tree: the frame split into settings.cells rectangles of equal
  // importance over frames [first, last] (their boxes, in tree pre-order,
  // into `out`).
  static void partition(const VideoCube& cube, std::int64_t first, std::int64_t last, const TreeSettings& settings,
                        std::uint64_t seed, std::vector<CubeBox>& out);
  // How many frames back the importance a leaf is weighed by reaches.
  static constexpr int kWindow = 6;
  // `follow`: the frames either side of the slice time its colour averages (at most L - 1).
  static constexpr int kFollowReach = 2;

  // Tests: copies of the cells held (live ones and those ended recently), in creation order.
  std::vector<MondrianCell> cells() const;
  std::size_t drawn() const { return drawn_; }

 private:
  struct Node {
    int x0 = 0, x1 = 0, y0 = 0, y1 = 0;
    int parent = -1, low = -1, high = -1;  // a leaf has no children
    int depth = 0;
    int cell = -1;      // a leaf's live cell (slot in cells_)
    double share = 0;   // of the importance, weighed this frame (leaves)
    bool used = false;
    bool touched = false;
  };
  struct Change {
    int node = -1;
    int kind = 0;  // 0 split, 1 merge (node: the parent), 2 rebalance (node: the parent), 3 renew
    double urgency = 0;
  };
  TreeSettings settings(const ParamSnapshot& params) const;
  void clear_locked();
  void fresh_tree(const VideoCube& cube, std::int64_t n, const TreeSettings& tree, std::uint64_t seed, bool hard);
  void evolve(const VideoCube& cube, std::int64_t n, const TreeSettings& tree, double fade);
  void record_colours(const VideoCube& cube, std::int64_t n);
  int new_node(int x0, int x1, int y0, int y1, int parent, int depth);
  void free_node(int node);
  int begin_cell(int node, std::int64_t n, bool hard);
  void end_cell(int node, std::int64_t n, bool hard);
  void split_node(const VideoCube& cube, int node, std::int64_t n, const CubeBox& whole, const TreeSettings& tree);
  void release_old_cells(std::int64_t n, double fade);
  int leaf_count() const;

  std::uint64_t seed_;
  ParamId cell_count_ = -1, blend_ = -1, aspect_ = -1, time_scale_ = -1, stability_ = -1, jitter_ = -1;
  ParamId fade_ = -1, line_width_ = -1, saturation_ = -1, palette_ = -1, seed_param_ = -1, colour_ = -1;

  mutable std::mutex mutex_;
  std::vector<MondrianCell> cells_;   // slots; reused once no slice can reach them
  std::vector<int> free_cells_;       // slots free
  std::vector<int> order_;            // slots in use, by id (creation order)
  std::vector<Node> nodes_;           // the tree; nodes_[root_]
  std::vector<int> free_nodes_;
  std::vector<Change> changes_;       // scratch
  std::vector<CubeBox> boxes_;        // scratch
  int root_ = -1;
  std::uint64_t next_id_ = 0;
  std::int64_t last_ = -1;            // the last frame ingested
  std::int64_t shot_start_ = -1;      // the frame the shot (or the stream) began
  std::uint64_t built_seed_ = 0;
  int width_ = 0, height_ = 0;
  int lookahead_ = 0, history_ = 1;   // cube's L; frames of colours kept per cell
  mutable std::size_t drawn_ = 0;
};

}  // namespace cubism::live
