// The time-base check the live timing tests share: every presented frame's t
// inside the look-ahead window, and its pixels (the frame-index pattern)
// showing that t, one constant apart from the source's numbering (the cube's
// frame 0 is the first frame it took). Frames sliced on or next to a frame
// standing in for a skipped one hold the frame before it: their pixels may
// show an earlier time, never a later frame.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <utility>
#include <cstdint>
#include <optional>
#include <vector>

#include "app/session.hpp"
#include "test_support.hpp"

namespace cubism::test {

struct ShownFrame {
  std::int64_t k = 0;
  double t = 0.0;          // what the engine sliced
  std::int64_t newest = -1;
  bool near_stand_in = false;
  capture::IndexReading reading;  // what the pixels say
};

inline ShownFrame shown_frame(app::FrameReport& report) {
  return {report.k, report.t, report.newest, report.near_stand_in, read_index(report.target->read_back())};
}

inline void expect_source_time(const std::vector<ShownFrame>& shown, int lookahead, const app::SessionStats& stats) {
  std::optional<double> origin;  // source index less cube time
  std::size_t checked = 0;
  bool told = false;
  // On the first frame that fails, the frames around it, to tell a hold from a shift.
  auto tell_around = [&](std::size_t at) {
    if (std::exchange(told, true)) return;
    for (std::size_t i = at >= 6 ? at - 6 : 0; i < std::min(shown.size(), at + 4); ++i)
      std::printf("  frame %lld: t %.3f newest %lld%s shows %.3f%s\n", static_cast<long long>(shown[i].k), shown[i].t,
                  static_cast<long long>(shown[i].newest), shown[i].near_stand_in ? " (near a stand-in)" : "",
                  shown[i].reading.time, shown[i].reading.ok ? "" : " (unreadable)");
  };
  for (std::size_t i = 0; i < shown.size(); ++i) {
    const ShownFrame& s = shown[i];
    const double lo = static_cast<double>(s.newest - lookahead - 1), hi = static_cast<double>(s.newest - lookahead);
    EXPECT_GT(s.t, lo - 1e-9) << "frame " << s.k << " newest " << s.newest;
    EXPECT_LE(s.t, hi + 1e-9) << "frame " << s.k << " newest " << s.newest;
    if (s.near_stand_in) {
      // The frame before, held, or a blend of it and the next real one
      // (frames k and k + 2: the pattern reads such a blend at most a frame
      // off): never a later frame than the one after t.
      if (s.reading.ok && origin) {
        EXPECT_LE(s.reading.time, s.t + *origin + 1.0) << "frame " << s.k;
      }
      continue;
    }
    ASSERT_TRUE(s.reading.ok) << "frame " << s.k;
    if (!origin) origin = std::round(s.reading.time - s.t);
    // The pixels carry t to about 1/100 of a frame.
    if (!(std::abs(s.reading.time - s.t - *origin) <= 0.02)) tell_around(i);
    EXPECT_NEAR(s.reading.time, s.t + *origin, 0.02)
        << "frame " << s.k << " newest " << s.newest << ": the pixels show another time than was sliced (" << stats.stood_in
        << " frames stood in, " << stats.dropped << " dropped)";
    ++checked;
  }
  EXPECT_GE(checked, shown.size() / 4) << stats.stood_in << " frames stood in";
  EXPECT_EQ(stats.time_base_restarts, 0);
}

}  // namespace cubism::test
