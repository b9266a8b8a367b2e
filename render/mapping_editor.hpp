// The output mapping's editor (`live --mapping FILE`, key M in the window):
// its logic, no GL and no ImGui, so the tests drive it as the mouse does.
// Every point of the mapping is a handle on the output (0..1, y down): the
// corner pin's four corners, the mesh's points (where the pin puts them),
// the masks' points. A press grabs the nearest handle within a radius (in
// output pixels); a drag moves it (a corner only while the pin stays a
// convex quad; a mesh point through the pin's inverse, so it stays under
// the mouse; where a mesh point lies under a corner, the corner is
// grabbed); with snapping on, a coordinate within the snap distance of
// the output's edges (0, 1) or of another handle's is set to it. Each drag
// can be undone (the last kHistory). save() writes the file fresh
// (write_mapping: comments in it are lost). render/mapping_editor_overlay.hpp
// draws it and feeds it the mouse; app/live_desk.cpp turns it on.
#pragma once

#include <cstddef>
#include <deque>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "render/mapping.hpp"

namespace cubism::render {

class MappingEditor {
 public:
  static constexpr std::size_t kHistory = 64;

  enum class Kind { corner, mesh_point, mask_point };
  struct Handle {
    Kind kind = Kind::corner;
    int index = 0;  // the corner (0..3), the mesh point (row-major), the mask
    int point = 0;  // the mask's point
    MapPoint at;    // on the output, 0..1, y down
  };

  // Edits `mapping`, saved to `file`, on an output of width x height pixels.
  MappingEditor(Mapping mapping, std::filesystem::path file, int width, int height);

  const Mapping& mapping() const { return mapping_; }
  const std::filesystem::path& file() const { return file_; }
  int width() const { return width_; }  // the output's pixels
  int height() const { return height_; }
  // The mapping from elsewhere (the file read again): the editor's copy, its history kept.
  void replace(const Mapping& mapping);

  // Every handle, where it is now (the corners first, then the mesh's points, then the masks').
  const std::vector<Handle>& handles() const { return handles_; }
  // The nearest handle to `at` within `radius` output pixels, or -1.
  int nearest(MapPoint at, double radius) const;

  // The mouse: pressed at `at` (grabs the nearest handle within `radius`
  // pixels; false if none), moved to `at` (the grabbed handle follows),
  // released. A press and release without a move changes nothing.
  bool press(MapPoint at, double radius);
  void drag(MapPoint at);
  void release();
  int grabbed() const { return grabbed_; }  // the handle held, or -1

  void set_snap(bool snap) { snap_ = snap; }
  bool snap() const { return snap_; }
  // How near (output pixels) a coordinate snaps.
  void set_snap_distance(double pixels) { snap_pixels_ = pixels; }
  // `at` with each coordinate snapped, as a drag of handle `moving` would be.
  MapPoint snapped(MapPoint at, int moving) const;

  // Back to before the last drag; false when there is none.
  bool undo();
  std::size_t undo_steps() const { return history_.size(); }

  // Writes the mapping to file(): "" or one line (also message()).
  std::string save();
  // True once after the mapping changed (a drag, an undo).
  bool take_changed() { return std::exchange(changed_, false); }
  const std::string& message() const { return message_; }

  bool visible() const { return visible_; }
  void toggle_visible() { visible_ = !visible_; }

 private:
  void find_handles();
  // Moves handle h to output point `to`; false (nothing moved) where the result would be no mapping.
  bool move(const Handle& h, MapPoint to);

  Mapping mapping_;
  std::filesystem::path file_;
  int width_, height_;
  std::vector<Handle> handles_;
  std::deque<Mapping> history_;
  int grabbed_ = -1;
  bool moved_ = false;  // the grabbed handle moved since its press
  bool snap_ = false;
  double snap_pixels_ = 8.0;
  bool changed_ = false;
  bool visible_ = false;
  std::string message_;
};

}  // namespace cubism::render
