// The JSON of a run's figures, defined once for its writers: `live` and
// `render --stats` (write_stats), `install --stats` (write_install_stats)
// and the end-to-end benchmark's cases (stats_json). The keys are the
// fields' names except where a group nests (docs/formats.md shows them).
#pragma once

#include <string>

#include <nlohmann/json.hpp>

#include "app/installation.hpp"
#include "app/session.hpp"

namespace cubism::app {

// SessionStats' flat fields; stats_json adds the groups (sizes, stages,
// controls, ...), so `nlohmann::json json = stats` alone is not the whole.
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SessionStats, frames_in, camera_outages, missed_deadlines, v4l2_out_written,
                                   v4l2_out_dropped, output_recorded, output_record_dropped, frames_out, dropped,
                                   stood_in, time_base_restarts, lookahead_frames, render_fps, end_to_end_fps, caught_up,
                                   held, switches, switches_superseded, cuts, cut_frames, input_switches,
                                   input_switch_held, quality_changes, quality_level, recording_gaps, renderer,
                                   tempo_source)
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(SessionStats::Audio, onsets, beats, bpm, confidence, blocks, dropped, reconnects,
                                   device)

// What `install --stats` writes of an installation's run.
struct InstallStats {
  std::int64_t frames_out = 0, scene_turns = 0, restarts = 0, missed_deadlines = 0;
};
NLOHMANN_DEFINE_TYPE_NON_INTRUSIVE(InstallStats, frames_out, scene_turns, restarts, missed_deadlines)

// Every figure of a live or render run, as --stats writes it.
nlohmann::json stats_json(const SessionStats& stats);
// install --stats FILE (as write_stats): "" or "cannot write the stats: ...".
std::string write_install_stats(const InstallResult& result, const std::string& path);

}  // namespace cubism::app
