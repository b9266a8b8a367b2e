// A shard set: the swept surfaces of the shards style (Video Cubism section
// 3.2.2). A line given at two or more keyframes sweeps a surface through
// the cube, linear between keyframes; a swept ellipse likewise (centre,
// axes, angle). Stored as JSON (docs/formats.md, "Shard sets").
//
// Coordinates are output space, [0,1]^2, x right, y down; angles in
// degrees, counter-clockwise on screen. Keyframe times are input frames, or
// seconds (time_unit "seconds": frames / fps), or beats of the tempo clock
// (time_unit "beats": tap tempo or MIDI clock); with a period the surfaces
// loop over it (for live input).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <glm/vec2.hpp>

namespace cubism::live {

struct LineKey {
  double t = 0.0;
  glm::dvec2 a{0.0}, b{1.0, 1.0};
};

struct EllipseKey {
  double t = 0.0;
  glm::dvec2 centre{0.5}, axes{0.1};  // semi-axes, output widths (x) and heights (y) before turning
  double angle = 0.0;
};

// Keyframes closer than this (in the set's unit) are the same keyframe.
inline constexpr double kSameKeyTime = 1e-6;

struct SweptLine {
  std::vector<LineKey> keys;  // by time
  // The line at time t: linear between the keyframes either side, held beyond them.
  LineKey at(double t) const;
  // Sets the keyframe at key.t (replacing one there), keeping the order.
  void set_key(const LineKey& key);
  // Removes the keyframe at t, unless it is the last one; true if removed.
  bool remove_key(double t);
};

struct SweptEllipse {
  std::vector<EllipseKey> keys;
  EllipseKey at(double t) const;
  void set_key(const EllipseKey& key);
  bool remove_key(double t);
};

struct ShardSet {
  enum class Unit { frames, seconds, beats } unit = Unit::frames;
  double period = 0.0;  // in the unit; 0: no loop
  std::vector<SweptLine> lines;
  std::vector<SweptEllipse> ellipses;
  int focus = 0;  // the line whose distance the shard looks may follow

  // Cube time (input frames; the tempo clock at `beats`) to the set's own time.
  double local_time(double frames, double fps, double beats = 0.0) const;

  // Parses the JSON text; "" or one line naming what is wrong (and where).
  static std::string parse(const std::string& text, ShardSet& out);
  static std::string load(const std::filesystem::path& file, ShardSet& out);
  std::string to_json() const;
  // Writes to_json() as write_output_file does (live/output_file.hpp): a
  // symlink's target, a device in place, never a half file. "" or one line.
  std::string save(const std::filesystem::path& file) const;

  // The set the style shows with no file: seven lines and an ellipse, about
  // twenty shards, drifting and looping every 500 frames.
  static ShardSet example();

  // Editing (the live window's shard editor): a new surface with one
  // keyframe (its index; -1 when 64 lines are there already), and removal
  // (the focus follows its line, or falls back to the first).
  int add_line(double t, glm::dvec2 a, glm::dvec2 b);
  int add_ellipse(double t, glm::dvec2 centre, glm::dvec2 axes, double angle);
  void remove_line(std::size_t index);
  void remove_ellipse(std::size_t index);
};

}  // namespace cubism::live
