// A style on a run's engine, stepped as `render` steps it: the style's
// and the analysis' parameters declared, `sets` applied, the snapshot
// published to the engine. Header-only (a template over the style).
#pragma once

#include <gtest/gtest.h>

#include <memory>
#include <string>
#include <vector>

#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "live/param_set.hpp"
#include "test_support.hpp"

namespace cubism::test {

template <typename StyleType>
struct StyleRun {
  live::ParamSet params;
  StyleType style{7};
  live::ParamSnapshot snapshot;
  std::unique_ptr<live::Engine> engine;

  StyleRun(const std::string& uri, const std::vector<std::string>& sets, int lookahead, int past) {
    style.declare(params);
    live::declare_analysis_params(params);
    for (const std::string& set : sets) EXPECT_EQ(params.set_text(set), "");
    live::EngineOptions options;
    options.lookahead = lookahead;
    options.past = past;
    engine = std::make_unique<live::Engine>(open_source(uri, false), std::vector<live::Style*>{&style}, 0, params,
                                            options);
    publish();
  }
  // Changes a parameter as the frame loop would: set, snapshot, publish.
  void set(const std::string& assignment) {
    EXPECT_EQ(params.set_text(assignment), "");
    publish();
  }
  void publish() {
    params.snapshot(snapshot);
    engine->publish_params(snapshot);
  }
  const live::VideoCube& cube() const { return engine->cube(); }
};

}  // namespace cubism::test
