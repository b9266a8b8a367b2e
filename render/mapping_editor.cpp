// The output mapping's editor, its logic. See mapping_editor.hpp.
#include "render/mapping_editor.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace cubism::render {

MappingEditor::MappingEditor(Mapping mapping, std::filesystem::path file, int width, int height)
    : mapping_(std::move(mapping)), file_(std::move(file)), width_(width), height_(height) {
  find_handles();
}

void MappingEditor::replace(const Mapping& mapping) {
  mapping_ = mapping;
  grabbed_ = -1;
  find_handles();
}

void MappingEditor::find_handles() {
  handles_.clear();
  for (int i = 0; i < 4; ++i) handles_.push_back({Kind::corner, i, 0, mapping_.corners[static_cast<std::size_t>(i)]});
  const Homography pin = mapping_.homography();
  for (std::size_t i = 0; i < mapping_.mesh.points.size(); ++i)
    handles_.push_back({Kind::mesh_point, static_cast<int>(i), 0, pin.apply(mapping_.mesh.points[i])});
  for (std::size_t m = 0; m < mapping_.masks.size(); ++m)
    for (std::size_t p = 0; p < mapping_.masks[m].points.size(); ++p)
      handles_.push_back({Kind::mask_point, static_cast<int>(m), static_cast<int>(p), mapping_.masks[m].points[p]});
}

int MappingEditor::nearest(MapPoint at, double radius) const {
  int best = -1;
  double best_distance = radius * radius;
  for (std::size_t i = 0; i < handles_.size(); ++i) {
    const double dx = (handles_[i].at.x - at.x) * width_, dy = (handles_[i].at.y - at.y) * height_;
    const double distance = dx * dx + dy * dy;
    if (distance < best_distance || (best < 0 && distance <= best_distance)) {  // a tie: the earlier (a corner over the mesh's own)
      best_distance = distance;
      best = static_cast<int>(i);
    }
  }
  return best;
}

bool MappingEditor::press(MapPoint at, double radius) {
  grabbed_ = nearest(at, radius);
  moved_ = false;
  if (grabbed_ < 0) return false;
  history_.push_back(mapping_);  // dropped again if it never moves
  if (history_.size() > kHistory) history_.pop_front();
  return true;
}

void MappingEditor::drag(MapPoint at) {
  if (grabbed_ < 0) return;
  const Handle h = handles_[static_cast<std::size_t>(grabbed_)];
  const MapPoint to = snap_ ? snapped(at, grabbed_) : at;
  if (to.x == h.at.x && to.y == h.at.y) return;
  if (!move(h, to)) return;
  moved_ = true;
  changed_ = true;
  find_handles();
}

void MappingEditor::release() {
  if (grabbed_ >= 0 && !moved_ && !history_.empty()) history_.pop_back();
  grabbed_ = -1;
}

MapPoint MappingEditor::snapped(MapPoint at, int moving) const {
  auto snap_one = [&](double value, double pixels_per_unit, bool x) {
    double best = value, best_distance = snap_pixels_ / pixels_per_unit;
    auto consider = [&](double target) {
      if (std::abs(target - value) <= best_distance) {
        best_distance = std::abs(target - value);
        best = target;
      }
    };
    consider(0.0);
    consider(1.0);
    // Not onto itself, nor, for a corner, onto the mesh's points: they move with the pin.
    const bool corner = moving >= 0 && handles_[static_cast<std::size_t>(moving)].kind == Kind::corner;
    for (std::size_t i = 0; i < handles_.size(); ++i)
      if (static_cast<int>(i) != moving && !(corner && handles_[i].kind == Kind::mesh_point))
        consider(x ? handles_[i].at.x : handles_[i].at.y);
    return best;
  };
  return {snap_one(at.x, width_, true), snap_one(at.y, height_, false)};
}

bool MappingEditor::move(const Handle& h, MapPoint to) {
  // Within what the file takes (parse_mapping's -4 .. 5), so a save reads back.
  auto in_range = [](MapPoint p) { return MapPoint{std::clamp(p.x, -4.0, 5.0), std::clamp(p.y, -4.0, 5.0)}; };
  to = in_range(to);
  switch (h.kind) {
    case Kind::corner: {
      std::array<MapPoint, 4> corners = mapping_.corners;
      corners[static_cast<std::size_t>(h.index)] = to;
      if (!check_corner_pin(corners).empty()) return false;  // folded or turned over: the corner stays
      mapping_.corners = corners;
      return true;
    }
    case Kind::mesh_point: {
      // The output point back through the pin into its square: the point stays under the mouse.
      const MapPoint square = mapping_.homography().inverse().apply(to);
      if (!std::isfinite(square.x) || !std::isfinite(square.y)) return false;
      mapping_.mesh.points[static_cast<std::size_t>(h.index)] = in_range(square);
      return true;
    }
    case Kind::mask_point:
      mapping_.masks[static_cast<std::size_t>(h.index)].points[static_cast<std::size_t>(h.point)] = to;
      return true;
  }
  return false;
}

bool MappingEditor::undo() {
  if (history_.empty()) return false;
  mapping_ = std::move(history_.back());
  history_.pop_back();
  grabbed_ = -1;
  changed_ = true;
  find_handles();
  return true;
}

std::string MappingEditor::save() {
  std::string error = write_mapping(file_, mapping_);
  message_ = error.empty() ? "saved " + file_.string() : error;
  return error;
}

}  // namespace cubism::render
