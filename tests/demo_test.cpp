// `make demo` with a display runs `live --cycle-styles SECONDS`: every style
// in turn, in the catalogue's order, each asked for through key N's door
// exactly SECONDS * fps output frames after the style before it showed
// (whatever the wall clock and however long that one took to be ready), and
// shown from then on once ready (its line in the control log, before the
// frame line of the frame it showed in). Under Xvfb, as `make test` runs it.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <regex>
#include <string>
#include <vector>

#include "live/style.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

struct Switch {
  std::string style;
  long long frame = -1;
};

TEST(Demo, LiveCyclesEveryStyleInTurnAPeriodAfterTheLastShowed) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  test::TempFolder dir("demo");
  const std::string log = (dir.path() / "controls.jsonl").string();
  constexpr long long kEvery = 20;   // --cycle-styles 0.8 at --fps 25
  constexpr long long kFrames = 240;  // 6 periods and 6 preparations of 20 frames each at most (1 to 7 under load)
  const auto& catalog = live::style_catalog();
  const std::size_t round = catalog.size();  // from mosaic round to mosaic
  const test::CommandResult run = test::run_cubism(
      "live -v --input 'synth:ball?size=160x120&fps=25' --style mosaic --fps 25 --lookahead 4 --cycle-styles 0.8"
      " --frames " + std::to_string(kFrames) + " --record-controls " + log +
      " --no-midi --no-hid --osc-port -1 --presets /nonexistent --no-panel");
  ASSERT_EQ(run.status, 0) << run.output;

  // Asked for: "style cycle: on to NAME at output frame K" in the log.
  std::vector<Switch> asked;
  const std::regex asked_line("style cycle: on to ([a-z]+) at output frame ([0-9]+)");
  for (std::sregex_iterator it(run.output.begin(), run.output.end(), asked_line), end; it != end; ++it)
    asked.push_back({(*it)[1].str(), std::stoll((*it)[2].str())});
  // Shown: each style line of the control log, at the output frame whose frame line follows it.
  std::vector<Switch> shown;
  std::ifstream in(log);
  long long frame = 0;
  const std::regex style_line("\"action\": \"style\".*\"target\": \"([a-z]+)\"");
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (line.find("\"source\": \"frame\"") != std::string::npos) ++frame;
    else if (std::regex_search(line, m, style_line)) shown.push_back({m[1].str(), frame});
  }
  EXPECT_EQ(frame, kFrames) << "a frame line for every output frame";

  for (std::size_t n = 0; n < asked.size(); ++n)
    std::printf("%s: asked for at frame %lld, shown from %lld\n", asked[n].style.c_str(), asked[n].frame,
                n < shown.size() ? shown[n].frame : -1LL);
  ASSERT_GE(shown.size(), round) << run.output;
  ASSERT_TRUE(asked.size() == shown.size() || asked.size() == shown.size() + 1) << run.output;  // the last, not ready yet
  for (std::size_t n = 0; n < asked.size(); ++n) {
    const std::string expected(catalog[(n + 1) % catalog.size()].name);
    EXPECT_EQ(asked[n].style, expected) << "switch " << n;
    EXPECT_EQ(asked[n].frame, (n == 0 ? 0 : shown[n - 1].frame) + kEvery)
        << "switch " << n << ": asked for a period after the style before it showed, exactly";
    if (n == shown.size()) break;
    EXPECT_EQ(shown[n].style, expected) << "switch " << n;
    EXPECT_GE(shown[n].frame, asked[n].frame) << "switch " << n << " shown before it was asked for";
  }
}

TEST(Demo, CyclingTheStylesOfAnInputBankIsRefused) {
  const test::CommandResult run = test::run_cubism(
      "live --input synth:ball --input synth:pan --cycle-styles 2 --frames 1 --no-midi --no-hid --osc-port -1");
  EXPECT_EQ(run.status, 2) << run.output;
  EXPECT_NE(run.output.find("--cycle-styles: not with more than one input"), std::string::npos) << run.output;
}

}  // namespace
}  // namespace cubism
