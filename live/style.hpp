// The CPU side of a look: its controls, what it needs of the cube, how it
// grows solids as frames arrive, and what is visible at an output time.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "live/param_set.hpp"
#include "live/slice_batch.hpp"
#include "live/time_controls.hpp"
#include "live/video_cube.hpp"

namespace cubism::live {

struct StyleNeeds {
  int lookahead = 0;       // frames after t the style reads
  int past = 0;            // frames before t the style reads
  AnalysisNeeds analysis;  // the fields of the cube it reads (none: it costs no analysis)
};

// What slice() may know besides t and the parameters.
struct SliceContext {
  std::int64_t oldest = 0;  // oldest frame the frame ring holds
  std::int64_t newest = 0;  // newest frame the frame ring holds
  int input_width = 0;
  int input_height = 0;
  int output_width = 0;
  int output_height = 0;
  double input_fps = 25.0;  // the input's frame rate (a shard set may keep time in seconds)
  double beats = 0.0;       // the tempo clock's beats at this frame (a shard set may keep time in beats)
  bool second_input = false;  // a second stream (`--input2`) is there for Polygon::video_source 1
  // L. A slice at t shows what the frames through floor(t) + L brought and
  // nothing later: render has ingested exactly those, live at least those
  // (and maybe the next, being ingested as it slices), so live equals render.
  // Negative: not said (a slice of everything ingested so far).
  int lookahead = -1;
};

struct ShardSet;

// A capability a style may declare (Style::editing): its look comes from a
// shard set that a person may edit while it shows (render/ShardEditor). Main
// thread only, as slice().
class ShardSetEditing {
 public:
  virtual const ShardSet& shards() const = 0;
  // Replaces the set; the next slice draws it.
  virtual void set_shards(ShardSet set) = 0;

 protected:
  ~ShardSetEditing() = default;
};

class Style {
 public:
  virtual ~Style() = default;

  virtual std::string_view name() const = 0;
  virtual std::string_view description() const = 0;

  // Start-up, once: declares this style's controls (full names "style.param").
  virtual void declare(ParamSet& params) = 0;
  // The look-ahead and past the current parameters need.
  virtual StyleNeeds needs(const ParamSnapshot& params) const = 0;
  // Start-up, after declare(): the controls whose value moves the time it
  // reads, each alone (the others at their defaults), for an output of
  // `output_aspect` (width / height). The cube's past grows to their ranges'
  // reach (within a memory limit) and their travel is mapped onto the part
  // the cube holds (docs/architecture.md, "Time"). Appends to `out`.
  virtual void time_controls(const ParamSet& /*params*/, double /*output_aspect*/, std::vector<TimeControl>& /*out*/) const {}
  // Analysis thread: frame n has been analysed and stored in the cube.
  virtual void ingest(const VideoCube& cube, std::int64_t n, const ParamSnapshot& params) = 0;
  // Analysis thread: no frame after `last` will come.
  virtual void end_of_stream(std::int64_t /*last*/) {}
  // Analysis thread: forget every solid grown so far; the next ingest may be
  // any frame (a style switched to catches up from the cube's oldest frame).
  virtual void restart() {}
  // Main thread: what is visible at output time t (input-frame units). Pure
  // with respect to t: the same t and parameters give the same batch. Appends
  // to `batch`, which the caller has cleared.
  virtual void slice(double t, const ParamSnapshot& params, const SliceContext& context, SliceBatch& batch) const = 0;

  // The shard set this style's look comes from, for an editor to change
  // (main thread); none: nothing of it is editable. The style keeps ownership.
  virtual ShardSetEditing* editing() { return nullptr; }
};

struct StyleEntry {
  std::string_view name;
  std::string_view description;
  std::unique_ptr<Style> (*make)(std::uint64_t seed);
  // The full-frame programs its batches may name (SliceBatch::passes),
  // built by the renderer at start-up.
  std::vector<const PassProgram*> passes = {};
};

// Every style the instrument has, in the order `cubism styles` lists them.
const std::vector<StyleEntry>& style_catalog();
const StyleEntry* find_style(std::string_view name);
std::string style_names();  // "mosaic, ..." for messages

}  // namespace cubism::live
