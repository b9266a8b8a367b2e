// The stats' JSON, defined once (app/stats_json.hpp): every key and value
// `live`/`render --stats` and `install --stats` write, pinned.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "app/stats_json.hpp"
#include "test_support.hpp"

namespace cubism::app {
namespace {

// Each figure its own value, so a key that reads the wrong field shows.
SessionStats every_figure() {
  SessionStats s;
  s.frames_in = 1, s.frames_out = 2, s.dropped = 3, s.stood_in = 4, s.time_base_restarts = 5;
  s.lookahead_frames = 6, s.render_fps = 7.5, s.end_to_end_fps = 8.5, s.caught_up = 9, s.held = 10;
  s.switches = 11, s.cuts = 12, s.cut_frames = {30, 60}, s.input_switches = 13, s.input_switch_held = 14;
  s.switches_superseded = 15, s.quality_changes = 16, s.quality_level = 17, s.recording_gaps = 18;
  s.switch_ready_median_ms = 19.5, s.switch_ready_max_ms = 20.5, s.renderer = "llvmpipe";
  s.control_latency_samples = 21, s.control_latency_median_ms = 22.5, s.control_latency_p95_ms = 23.5;
  s.recorded_frames = 24, s.recording_dropped = 25, s.camera_outages = 26, s.output_recorded = 27;
  s.output_record_dropped = 28, s.missed_deadlines = 29, s.v4l2_out_written = 30, s.v4l2_out_dropped = 31;
  s.control_events = 32, s.control_bad = 33, s.control_coalesced = 34, s.control_dropped = 35;
  s.width = 320, s.height = 240, s.stages = {{"capture", 0.5, 1.5}, {"draw", 2.5, 3.5}};
  s.drawn_median = 36, s.drawn_max = 37, s.tempo_source = "link";
  s.audio = SessionStats::Audio{38, 39, 120.5, 0.75, 40, 41, 42, "jack"};
  s.stream_out_written = 43, s.stream_out_dropped = 44, s.stream_out_reconnects = 45;
  s.frame_interval_samples = 46, s.frame_interval_median_ms = 47.5, s.frame_interval_p95_ms = 48.5;
  s.frame_interval_max_ms = 49.5;
  return s;
}

TEST(StatsJson, EveryFigureUnderItsKey) {
  const nlohmann::json expected = nlohmann::json::parse(R"({
    "frames_in": 1, "frames_out": 2, "dropped": 3, "stood_in": 4, "time_base_restarts": 5,
    "lookahead_frames": 6, "render_fps": 7.5, "end_to_end_fps": 8.5, "caught_up": 9, "held": 10,
    "switches": 11, "cuts": 12, "cut_frames": [30, 60], "input_switches": 13, "input_switch_held": 14,
    "switches_superseded": 15, "quality_changes": 16, "quality_level": 17, "recording_gaps": 18,
    "switch_ready_ms": {"median_ms": 19.5, "max_ms": 20.5}, "renderer": "llvmpipe",
    "control_latency_ms": {"median_ms": 22.5, "p95_ms": 23.5, "samples": 21},
    "recording": {"frames": 24, "dropped": 25}, "camera_outages": 26, "output_recorded": 27,
    "output_record_dropped": 28, "missed_deadlines": 29, "v4l2_out_written": 30, "v4l2_out_dropped": 31,
    "controls": {"events": 32, "bad": 33, "coalesced": 34, "dropped": 35}, "size": [320, 240],
    "stages": {"capture": {"median_ms": 0.5, "p95_ms": 1.5}, "draw": {"median_ms": 2.5, "p95_ms": 3.5}},
    "drawn": {"median": 36, "max": 37}, "tempo_source": "link",
    "audio": {"onsets": 38, "beats": 39, "bpm": 120.5, "confidence": 0.75, "blocks": 40, "dropped": 41,
              "reconnects": 42, "device": "jack"},
    "stream_out": {"written": 43, "dropped": 44, "reconnects": 45},
    "frame_interval_ms": {"samples": 46, "median_ms": 47.5, "p95_ms": 48.5, "max_ms": 49.5}})");
  EXPECT_EQ(stats_json(every_figure()), expected) << stats_json(every_figure()).dump(2);
}

// Without sound in, a recording or control latency, their groups are absent.
TEST(StatsJson, GroupsWithoutFiguresAreLeftOut) {
  const nlohmann::json json = stats_json(SessionStats{});
  for (const char* key : {"audio", "recording", "control_latency_ms", "stages", "stream_out", "frame_interval_ms"}) EXPECT_FALSE(json.contains(key)) << key;
  EXPECT_EQ(json["size"], nlohmann::json::array({0, 0}));
  EXPECT_EQ(json["tempo_source"], "none");
}

TEST(StatsJson, AnInstallationsRunUnderItsKeys) {
  test::TempFolder folder("stats-json");
  const std::string path = (folder.path() / "stats.json").string();
  InstallResult result;
  result.frames_out = 75, result.scene_starts = 3, result.restarts = 1, result.missed_deadlines = 2;
  result.recorded = 9;  // not a figure install --stats writes
  ASSERT_EQ(write_install_stats(result, path), "");
  std::stringstream text;
  text << std::ifstream(path).rdbuf();
  EXPECT_EQ(text.str(), "{\n  \"frames_out\": 75,\n  \"missed_deadlines\": 2,\n  \"restarts\": 1,\n  \"scene_turns\": 3\n}\n");
  EXPECT_EQ(write_install_stats(result, (folder.path() / "no-folder" / "stats.json").string()).rfind("cannot write the stats: ", 0),
            0u);
}

}  // namespace
}  // namespace cubism::app
