// The list of styles. A new style adds one entry here: its name, its
// description, how to make it and the pass programs its batches name.
#include "live/style.hpp"
#include "live/styles/impressionist.hpp"
#include "live/styles/mondrian.hpp"
#include "live/styles/mosaic.hpp"
#include "live/styles/shards.hpp"
#include "live/styles/timeslice.hpp"
#include "live/styles/voronoi.hpp"

namespace cubism::live {

const std::vector<StyleEntry>& style_catalog() {
  static const std::vector<StyleEntry> catalog = {
      {"mosaic", "Hockney photo mosaic: a grid of video tiles, each scaled, shifted, turned, zoomed and "
                 "delayed by its own stable random perturbation",
       [](std::uint64_t seed) -> std::unique_ptr<Style> { return std::make_unique<MosaicStyle>(seed); }},
      {"impressionist", "impressionist stroke-solids: brush strokes that follow the optical flow through the cube, "
                        "born where the frame is thinly covered, tapered at both ends",
       [](std::uint64_t seed) -> std::unique_ptr<Style> { return std::make_unique<ImpressionistStyle>(seed); }},
      {"voronoi", "Cubist diamonds: each frame a slice of 3D Voronoi cells whose seeds are placed by importance "
                  "as frames arrive, so cells grow and shrink instead of flickering",
       [](std::uint64_t seed) -> std::unique_ptr<Style> { return std::make_unique<VoronoiStyle>(seed); },
       {&VoronoiStyle::kEdgesPass}},
      {"mondrian", "Mondrian: the cube cut by a space-time kd-tree into cells of equal importance, flat rectangles "
                   "between black lines, crossfaded so nothing pops",
       [](std::uint64_t seed) -> std::unique_ptr<Style> { return std::make_unique<MondrianStyle>(seed); }},
      {"shards", "Cubist shards: lines swept through the cube cut each frame into shards, each showing the "
                 "video zoomed and shifted in time by its own amount (a shard set: --shards FILE)",
       [](std::uint64_t seed) -> std::unique_ptr<Style> { return std::make_unique<ShardsStyle>(seed); }},
      {"timeslice", "Futurist time slices: each pixel shows the cube at its own moment (a tilted plane, a wave, "
                    "a cone, or slit-scan), with multi-exposure echoes of the moments before",
       [](std::uint64_t seed) -> std::unique_ptr<Style> { return std::make_unique<TimesliceStyle>(seed); },
       {&TimesliceStyle::kPass}},
  };
  return catalog;
}

const StyleEntry* find_style(std::string_view name) {
  for (const StyleEntry& entry : style_catalog())
    if (entry.name == name) return &entry;
  return nullptr;
}

std::string style_names() {
  std::string names;
  for (const StyleEntry& entry : style_catalog()) names += (names.empty() ? "" : ", ") + std::string(entry.name);
  return names;
}

}  // namespace cubism::live
