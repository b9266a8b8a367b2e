// Parameters: declarations, "NAME=VALUE" parsing with its errors, variance
// partners, and the posted-change door.
#include <gtest/gtest.h>

#include <thread>

#include "live/param_set.hpp"

namespace cubism::live {
namespace {

class ParamSetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    zoom = params.add_real_with_variance("mosaic.zoom", 0.25, 4.0, 1.0, 2.0, 0.1, "x", "magnification");
    grid = params.add_integer("mosaic.grid_x", 1, 64, 8, "columns");
    fill = params.add_choice("mosaic.gap_fill", {"black", "video"}, 0, "gaps");
    flag = params.add_boolean("mosaic.flag", false, "a flag");
  }
  ParamSet params;
  ParamId zoom = -1, grid = -1, fill = -1, flag = -1;
};

TEST_F(ParamSetTest, VariancePartnerIsDeclaredWithItsMean) {
  const ParamId var = params.spec(zoom).variance;
  ASSERT_GE(var, 0);
  EXPECT_EQ(params.spec(var).name, "mosaic.zoom.var");
  EXPECT_EQ(params.spec(var).variance_of, zoom);
  EXPECT_DOUBLE_EQ(params.value(var), 0.1);
  EXPECT_EQ(params.find("mosaic.zoom.var"), var);
}

TEST_F(ParamSetTest, SetTextParsesEachType) {
  EXPECT_EQ(params.set_text("mosaic.zoom=2.5"), "");
  EXPECT_DOUBLE_EQ(params.value(zoom), 2.5);
  EXPECT_EQ(params.set_text("mosaic.grid_x=12"), "");
  EXPECT_DOUBLE_EQ(params.value(grid), 12);
  EXPECT_EQ(params.set_text("mosaic.gap_fill=video"), "");
  EXPECT_DOUBLE_EQ(params.value(fill), 1);
  EXPECT_EQ(params.set_text("mosaic.flag=on"), "");
  EXPECT_DOUBLE_EQ(params.value(flag), 1);
}

TEST_F(ParamSetTest, BadAssignmentsNameWhatIsWrongAndKeepTheValue) {
  EXPECT_NE(params.set_text("mosaic.zom=2").find("unknown parameter \"mosaic.zom\""), std::string::npos);
  EXPECT_NE(params.set_text("mosaic.zoom=9").find("out of range [0.25, 4]"), std::string::npos);
  EXPECT_NE(params.set_text("mosaic.zoom=abc").find("not a number"), std::string::npos);
  EXPECT_NE(params.set_text("mosaic.grid_x=2.5").find("not a whole number"), std::string::npos);
  EXPECT_NE(params.set_text("mosaic.gap_fill=grey").find("one of: black, video"), std::string::npos);
  EXPECT_NE(params.set_text("mosaic.zoom").find("expected NAME=VALUE"), std::string::npos);
  EXPECT_NE(params.set_text("mosaic.zoom=nan").find("not a"), std::string::npos);
  EXPECT_DOUBLE_EQ(params.value(zoom), 1.0);
  EXPECT_DOUBLE_EQ(params.value(grid), 8.0);
}

TEST_F(ParamSetTest, PostedChangesApplyInOrderClampedAndOnlyWhenApplied) {
  ParamSnapshot before;
  params.snapshot(before);
  params.post(zoom, 3.0);
  params.post(zoom, 99.0);  // clamped to 4
  params.post(grid, 3.4);   // rounded
  EXPECT_DOUBLE_EQ(params.value(zoom), 1.0);
  EXPECT_EQ(params.apply_posted(), 3u);
  EXPECT_DOUBLE_EQ(params.value(zoom), 4.0);
  EXPECT_DOUBLE_EQ(params.value(grid), 3.0);
  EXPECT_DOUBLE_EQ(before[zoom], 1.0);  // an earlier snapshot does not change
}

TEST_F(ParamSetTest, WritersOnOtherThreadsNeverLoseAChange) {
  std::thread writer([&] {
    for (int i = 1; i <= 1000; ++i) params.post(grid, 1 + i % 64);
  });
  std::size_t applied = 0;
  while (applied < 1000) applied += params.apply_posted();
  writer.join();
  EXPECT_EQ(applied, 1000u);
  EXPECT_DOUBLE_EQ(params.value(grid), 1 + 1000 % 64);
}

// What a message quotes of an assignment is cut to a sane length and kept
// on one line, however long the value or name it was given.
TEST_F(ParamSetTest, AHugeValueOrNameIsQuotedCutOnOneLine) {
  const std::string big = std::string(100'000, 'a') + "\nsecond line";
  for (const std::string& assignment :
       {"mosaic.zoom=" + big, "mosaic.gap_fill=" + big, "mosaic.flag=" + big, big + "=1", big}) {
    const std::string error = params.set_text(assignment);
    ASSERT_NE(error, "") << assignment.substr(0, 40);
    EXPECT_LT(error.size(), 300u) << error.substr(0, 300);
    EXPECT_EQ(error.find('\n'), std::string::npos) << error.substr(0, 300);
    EXPECT_NE(error.find("aaa...\""), std::string::npos) << error.substr(0, 300);
  }
  // A short one is quoted whole, its control characters written out.
  EXPECT_NE(params.set_text("mosaic.zoom=a\tb").find("\"a\\tb\" is not a number"), std::string::npos)
      << params.set_text("mosaic.zoom=a\tb");
  EXPECT_DOUBLE_EQ(params.value(zoom), 1.0);
}

}  // namespace
}  // namespace cubism::live
