// A run's figures, gathered from its scene once it is over, and written as
// JSON (`--stats FILE`).
#pragma once

#include "app/failure.hpp"
#include "app/scene.hpp"
#include "app/session.hpp"
#include "app/show_outputs.hpp"

namespace cubism::app {

// The result of a run that stopped with `failure`: its status from its kind.
SessionResult result_of(const Failure& failure);

// What every run reports of its scene: sizes, frames in and dropped, the
// stages, render_fps, the controls' counters, what the styles drew.
void collect_scene_stats(Scene& scene, const SessionOptions& options, SessionStats& stats);

// What the outputs wrote and dropped (the recording of the output, v4l2,
// the stream) and the intervals between presented frames; after finish().
void collect_output_stats(const ShowOutputs& outputs, SessionStats& stats);

// The result of a run that went to its end: `stats` completed with its
// scene's, and written to --stats FILE if asked (a file that cannot be
// written is status 1, the stats still returned).
SessionResult finished_run(Scene& scene, const SessionOptions& options, SessionStats stats);

}  // namespace cubism::app
