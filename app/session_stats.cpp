// A run's figures. See session_stats.hpp; write_stats is declared in session.hpp.
#include "app/session_stats.hpp"

#include "app/frame_loop.hpp"
#include "app/stats_json.hpp"
#include "live/output_file.hpp"

namespace cubism::app {

SessionResult result_of(const Failure& failure) { return {failure.exit_status(), failure.message, {}}; }

void collect_scene_stats(Scene& scene, const SessionOptions& options, SessionStats& stats) {
  live::Engine& engine = scene.engine();
  const Prepared& p = scene.prepared();
  stats.width = p.width;
  stats.height = p.height;
  stats.lookahead_frames = options.lookahead;
  stats.frames_in = engine.frames_in();
  stats.camera_outages = engine.source_outages();
  stats.dropped = engine.dropped();
  stats.stood_in = engine.frames_stood_in();
  stats.time_base_restarts = engine.time_base_restarts();
  live::StageTimes& times = engine.times();
  stats.render_fps = render_fps(times);
  const live::Engine::SwitchSummary switches = engine.switch_summary();
  stats.switches = switches.count;
  stats.switches_superseded = switches.superseded;
  stats.switch_ready_median_ms = switches.median_ms;
  stats.switch_ready_max_ms = switches.max_ms;
  const live::Engine::CutSummary& cuts = engine.cuts();
  stats.cuts = cuts.count;
  stats.cut_frames.assign(cuts.recent.begin(), cuts.recent.begin() + static_cast<std::ptrdiff_t>(cuts.recent_count));
  stats.quality_changes = engine.quality_changes();
  stats.quality_level = engine.quality_level();
  for (std::size_t i = 0; i < static_cast<std::size_t>(live::Stage::count); ++i) {
    const live::StageSummary summary = times.summary(static_cast<live::Stage>(i));
    stats.stages.push_back({std::string(live::kStageNames[i]), summary.median_ms, summary.p95_ms});
  }
  Controls& controls = scene.controls();
  const Controls::Latency latency = controls.latency();
  stats.control_latency_samples = latency.samples;
  stats.control_latency_median_ms = latency.median_ms;
  stats.control_latency_p95_ms = latency.p95_ms;
  const controllers::ControlCounters& c = controls.router().counters();
  stats.control_events = c.midi + c.osc + c.hid;
  stats.control_bad = c.bad;
  stats.control_coalesced = c.coalesced;
  stats.control_dropped = controls.inbox().dropped();
  stats.tempo_source = controllers::Tempo::stats_name(controls.router().tempo().source());
  scene.drawn().summarise(stats);
}

void collect_output_stats(const ShowOutputs& outputs, SessionStats& stats) {
  const OutputCounts counts = outputs.counts();
  stats.output_recorded = counts.recorded;
  stats.output_record_dropped = counts.record_dropped;
  stats.v4l2_out_written = counts.v4l2_written;
  stats.v4l2_out_dropped = counts.v4l2_dropped;
  stats.stream_out_written = counts.stream_written;
  stats.stream_out_dropped = counts.stream_dropped;
  stats.stream_out_reconnects = counts.stream_reconnects;
  const FrameIntervals::Summary intervals = outputs.intervals().summary();
  stats.frame_interval_samples = intervals.samples;
  stats.frame_interval_median_ms = intervals.median_ms;
  stats.frame_interval_p95_ms = intervals.p95_ms;
  stats.frame_interval_max_ms = intervals.max_ms;
}

SessionResult finished_run(Scene& scene, const SessionOptions& options, SessionStats stats) {
  collect_scene_stats(scene, options, stats);
  if (!options.stats_file.empty())
    if (std::string error = write_stats(stats, options.stats_file); !error.empty()) return {1, error, stats};
  return {0, {}, stats};
}

nlohmann::json stats_json(const SessionStats& stats) {
  nlohmann::json json = stats;
  json["switch_ready_ms"] = {{"median_ms", stats.switch_ready_median_ms}, {"max_ms", stats.switch_ready_max_ms}};
  json["drawn"] = {{"median", stats.drawn_median}, {"max", stats.drawn_max}};
  if (stats.recorded_frames > 0 || stats.recording_dropped > 0)
    json["recording"] = {{"frames", stats.recorded_frames}, {"dropped", stats.recording_dropped}};
  if (stats.stream_out_written > 0 || stats.stream_out_dropped > 0 || stats.stream_out_reconnects > 0)
    json["stream_out"] = {{"written", stats.stream_out_written},
                          {"dropped", stats.stream_out_dropped},
                          {"reconnects", stats.stream_out_reconnects}};
  if (stats.frame_interval_samples > 0)
    json["frame_interval_ms"] = {{"median_ms", stats.frame_interval_median_ms},
                                 {"p95_ms", stats.frame_interval_p95_ms},
                                 {"max_ms", stats.frame_interval_max_ms},
                                 {"samples", stats.frame_interval_samples}};
  if (stats.audio) json["audio"] = *stats.audio;
  json["size"] = {stats.width, stats.height};
  json["controls"] = {{"events", stats.control_events},
                      {"bad", stats.control_bad},
                      {"coalesced", stats.control_coalesced},
                      {"dropped", stats.control_dropped}};
  if (stats.control_latency_samples > 0)
    json["control_latency_ms"] = {{"median_ms", stats.control_latency_median_ms},
                                  {"p95_ms", stats.control_latency_p95_ms},
                                  {"samples", stats.control_latency_samples}};
  for (const StageStats& stage : stats.stages)
    json["stages"][stage.name] = {{"median_ms", stage.median_ms}, {"p95_ms", stage.p95_ms}};
  return json;
}

namespace {
// A symlink writes its target, a device is written in place, a file through a partial moved into place.
std::string write_stats_json(const nlohmann::json& json, const std::string& path) {
  if (std::string error = live::write_output_file(path, json.dump(2) + "\n"); !error.empty())
    return "cannot write the stats: " + error;
  return {};
}
}  // namespace

std::string write_stats(const SessionStats& stats, const std::string& path) {
  return write_stats_json(stats_json(stats), path);
}

std::string write_install_stats(const InstallResult& result, const std::string& path) {
  return write_stats_json(InstallStats{result.frames_out, result.scene_starts, result.restarts, result.missed_deadlines},
                          path);
}

}  // namespace cubism::app
