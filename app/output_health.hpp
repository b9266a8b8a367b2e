// The installation's watch on its picture: what is wrong with a scene that
// runs but does not show what it should. A pure state machine, fed a few
// times a second; the installation restarts the scene on its verdict.
//   absent: the scene gave no picture for `absent_seconds` (its look-ahead never filled);
//   silent: no input frame came for `silent_seconds`;
//   stuck:  the same picture (checksum) for `stuck_seconds` while the input changed (and mix.master > 0);
//   black:  mean luma under 2/255 for `black_seconds` while mix.master > 0 and the input is not black.
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace cubism::app {

struct WatchSettings {
  double absent_seconds = 2.0, stuck_seconds = 10.0, black_seconds = 10.0, silent_seconds = 10.0;
};

enum class HealthVerdict { fine, absent, silent, stuck, black };

// One look at the scene, at `now` seconds of the installation's clock.
struct HealthSample {
  double now = 0.0;
  bool has_picture = false;       // the scene has shown a picture since the last look
  bool input_arrived = false;     // input frames came since the last look
  std::uint64_t picture_checksum = 0;
  double picture_luma = 0.0;      // mean, 0..1
  std::uint64_t input_checksum = 0;
  double input_luma = 0.0;        // mean, 0..1
  bool master_on = true;          // mix.master > 0
};

class OutputHealth {
 public:
  explicit OutputHealth(WatchSettings settings) : settings_(settings) {}

  // A scene (re)started at `now`: everything is fine until shown otherwise.
  void reset(double now);
  // The verdict after this look; anything but fine names what to restart for.
  HealthVerdict look(const HealthSample& sample);
  // "the output was black for 10.0 s", for the log.
  std::string describe(HealthVerdict verdict) const;

 private:
  WatchSettings settings_;
  double last_picture_ = 0.0, last_input_ = 0.0;
  bool have_checksums_ = false;
  std::uint64_t picture_checksum_ = 0, input_checksum_ = 0;
  double same_picture_since_ = 0.0;
  bool input_changed_since_ = false;  // while the picture stayed the same
  double black_since_ = -1.0;
};

// What the watch reads of a picture: a checksum of every `stride`-th byte
// and the mean luma (Rec. 601) of the pixels it visited. RGB, 3 bytes a pixel.
struct PictureSummary {
  std::uint64_t checksum = 0;
  double luma = 0.0;
};
PictureSummary summarise_picture(std::span<const std::uint8_t> rgb, std::size_t pixel_stride = 7);

}  // namespace cubism::app
