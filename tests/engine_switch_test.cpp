// Style switches prepared in the background: new frames keep coming first
// and the current style keeps running while the new one catches up over the
// frames it needs; render's synchronous switch starts where the cube and L
// say and gives the batch of a style that ran all along; the summed-area
// tables survive switches; live switches under the analysis thread.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "live/engine.hpp"
#include "live/frame_analyser.hpp"
#include "live/frame_queue.hpp"
#include "live/style.hpp"
#include "live/styles/impressionist.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using namespace std::chrono_literals;

constexpr int kLookahead = 10;
constexpr int kPast = 20;
const char* const kSource = "synth:pan?size=160x120";

// A style that counts what it was given and reads no analysis.
class CountingStyle final : public live::Style {
 public:
  std::string_view name() const override { return "counting"; }
  std::string_view description() const override { return "counts ingested frames"; }
  void declare(live::ParamSet&) override {}
  live::StyleNeeds needs(const live::ParamSnapshot&) const override { return {}; }
  void ingest(const live::VideoCube&, std::int64_t n, const live::ParamSnapshot&) override {
    std::lock_guard lock(mutex_);
    ingested_.push_back(n);
  }
  void slice(double, const live::ParamSnapshot&, const live::SliceContext&, live::SliceBatch&) const override {}
  std::vector<std::int64_t> frames() const {
    std::lock_guard lock(mutex_);
    return ingested_;
  }
  std::int64_t last() const {
    std::lock_guard lock(mutex_);
    return ingested_.empty() ? -1 : ingested_.back();
  }

 private:
  mutable std::mutex mutex_;
  std::vector<std::int64_t> ingested_;
};

// Every catalogue style (index as in the catalogue) and, last, a counting style, on one engine.
struct Session {
  live::ParamSet params;
  std::vector<std::unique_ptr<live::Style>> owned;
  CountingStyle counting;
  std::vector<live::Style*> styles;
  live::ParamSnapshot snapshot;
  std::unique_ptr<live::Engine> engine;

  Session(const std::string& first, std::unique_ptr<capture::FrameSource> source = nullptr,
          live::AnalysisNeeds always = {}) {
    for (const live::StyleEntry& entry : live::style_catalog()) {
      owned.push_back(entry.make(7));
      owned.back()->declare(params);
      styles.push_back(owned.back().get());
    }
    styles.push_back(&counting);
    live::declare_analysis_params(params);
    params.snapshot(snapshot);
    live::EngineOptions options;
    options.lookahead = kLookahead;
    options.past = kPast;
    options.always = always;
    engine = std::make_unique<live::Engine>(source ? std::move(source) : test::open_source(kSource, false), styles,
                                            index(first), params, options);
    engine->publish_params(snapshot);
  }
  std::size_t index(const std::string& name) const {
    if (name == "counting") return styles.size() - 1;
    for (std::size_t i = 0; i < live::style_catalog().size(); ++i)
      if (live::style_catalog()[i].name == name) return i;
    ADD_FAILURE() << "no style " << name;
    return 0;
  }
  const live::Style& style(const std::string& name) const { return *styles[index(name)]; }
  live::StyleNeeds needs(const std::string& name) const { return style(name).needs(snapshot); }
  // Render's switch: asked for and carried out at once.
  void switch_to(const std::string& name) {
    engine->request_style(index(name));
    engine->switch_style_if_idle();
    ASSERT_EQ(engine->active_style(), index(name)) << name << ": render switches at once";
  }
  // The active style's batch at output time t, as a list of numbers.
  std::vector<double> batch_at(double t) const {
    live::SliceBatch batch;
    const live::VideoCube& cube = engine->cube();
    engine->style(engine->active_style()).slice(t, snapshot, {cube.oldest(), cube.newest(), 160, 120, 160, 120}, batch);
    std::vector<double> out{batch.background.r, batch.background.g, batch.background.b, batch.background_time};
    for (const live::FullFramePass& pass : batch.passes) {
      out.push_back(pass.time);
      for (const glm::vec4& v : pass.values) out.insert(out.end(), {v.x, v.y, v.z, v.w});
    }
    for (const live::Sprite& s : batch.sprites)
      out.insert(out.end(), {s.centre.x, s.centre.y, s.size.x, s.size.y, s.angle, s.colour.r, s.colour.g, s.colour.b,
                             s.colour.a, s.source_time, s.distance_z});
    for (const live::Polygon& p : batch.polygons) out.insert(out.end(), {p.source_time, p.anchor.x, p.anchor.y});
    for (const glm::vec2& v : batch.polygon_vertices) out.insert(out.end(), {v.x, v.y});
    return out;
  }
};

// The first frame a style switched to at newest frame n ingests: its past before n - L - 1.
std::int64_t start_for(const Session& run, const std::string& style, std::int64_t newest) {
  return std::max(run.engine->cube().oldest(), newest - kLookahead - 1 - run.needs(style).past);
}

TEST(SwitchInBackground, EveryNewFrameIsTakenByTheCurrentStyleWhileTheSwitchIsPrepared) {
  Session run("counting");
  run.engine->step_until(40);
  run.engine->request_style(run.index("impressionist"));
  const std::int64_t first = start_for(run, "impressionist", 40);  // it starts as the next frame comes
  // Frames come one by one and no idle time is given to the switch: each is
  // analysed, stored and ingested by the current style; the switch waits.
  for (std::int64_t n = 41; n <= 46; ++n) {
    EXPECT_EQ(run.engine->step_until(n), n) << "the cube's newest frame advances";
    EXPECT_EQ(run.counting.last(), n) << "the current style took frame " << n;
    EXPECT_EQ(run.engine->active_style(), run.index("counting")) << "the switch is still prepared";
  }
  // Idle time: each piece of the catch-up takes at least a frame, so it is
  // done within as many pieces as it has frames.
  int pieces = 0;
  while (run.engine->advance_switches()) ASSERT_LE(++pieces, 46 - first + 1);
  EXPECT_EQ(run.engine->active_style(), run.index("impressionist"));
  const live::AnalysisNeeds needed = run.needs("impressionist").analysis;
  for (std::int64_t n = first; n <= 46; ++n)
    EXPECT_TRUE(run.engine->cube().analysis(n).computed.covers(needed)) << "frame " << n << " analysed again, kept";
  EXPECT_FALSE(run.engine->cube().analysis(first - 1).computed.covers(needed))
      << "the frames before its own past are not analysed again";
  run.engine->step_until(47);
  EXPECT_TRUE(run.engine->cube().analysis(47).computed.covers(needed));
  const live::Engine::SwitchSummary summary = run.engine->switch_summary();
  EXPECT_EQ(summary.count, 1);
  EXPECT_GE(summary.max_ms, summary.median_ms);
}

TEST(SwitchInBackground, NewFramesBetweenPiecesOfTheCatchUpDelayItBoundedly) {
  for (const char* style : {"impressionist", "voronoi", "mondrian"}) {
    Session run("counting");
    run.engine->step_until(40);
    run.engine->request_style(run.index(style));
    // A frame, then two pieces of catch-up: the distance to the newest
    // frame shrinks by a frame or more each time.
    const std::int64_t gap = 40 - start_for(run, style, 40) + 1;
    std::int64_t n = 40;
    while (run.engine->active_style() != run.index(style)) {
      ASSERT_LE(n - 40, gap) << style;
      run.engine->step_until(++n);
      EXPECT_EQ(run.counting.last(), n) << style;
      run.engine->advance_switches();
      run.engine->advance_switches();
    }
    EXPECT_EQ(run.engine->switch_summary().count, 1);
  }
}

TEST(SwitchInBackground, AskingBackForTheCurrentStyleCancelsTheSwitch) {
  Session run("counting");
  run.engine->step_until(30);
  run.engine->request_style(run.index("voronoi"));
  run.engine->step_until(31);
  run.engine->advance_switches();
  run.engine->request_style(run.index("counting"));
  EXPECT_FALSE(run.engine->advance_switches());
  run.engine->step_until(32);
  EXPECT_EQ(run.engine->active_style(), run.index("counting"));
  EXPECT_EQ(run.counting.last(), 32);
  EXPECT_EQ(run.engine->switch_summary().count, 0);
}

// Render: the style switched to shows, at every output time from the
// switch on, what it shows having run from the start, where its batch
// depends only on its own past and look-ahead (voronoi's slab, the mosaic,
// the time slice).
TEST(RenderSwitch, GivesTheBatchOfTheStyleRunningAllAlong) {
  for (const char* style : {"voronoi", "mosaic", "timeslice"}) {
    Session switched("mondrian"), all_along(style);
    switched.engine->step_until(30);
    switched.switch_to(style);
    for (std::int64_t newest = 30; newest <= 40; ++newest) {
      switched.engine->step_until(newest);
      all_along.engine->step_until(newest);
      const double t = static_cast<double>(newest - kLookahead);
      EXPECT_EQ(switched.batch_at(t), all_along.batch_at(t)) << style << " at t = " << t;
    }
  }
}

// Render: where a style's batch carries history of its own (mondrian's
// blocks and their cuts, voronoi's seeds) the switch starts at a frame that
// depends only on the cube and L, so whatever style came before (and what
// it had analysed), the same frames give the same batch.
TEST(RenderSwitch, StartsWhereTheCubeAndLSayWhateverCameBefore) {
  for (const char* style : {"mondrian", "voronoi"}) {
    Session from_mosaic("mosaic"), from_voronoi("voronoi"), from_impressionist("impressionist");
    for (Session* run : {&from_mosaic, &from_voronoi, &from_impressionist}) {
      run->engine->step_until(35);
      if (run->engine->active_style() == run->index(style)) run->switch_to("counting");
      run->switch_to(style);
      run->engine->step_until(38);
    }
    for (double t : {25.0, 27.5, 28.0}) {
      const std::vector<double> expected = from_mosaic.batch_at(t);
      EXPECT_GT(expected.size(), 5u) << style << ": something is drawn at t = " << t;
      EXPECT_EQ(from_voronoi.batch_at(t), expected) << style << " at t = " << t;
      EXPECT_EQ(from_impressionist.batch_at(t), expected) << style << " at t = " << t;
    }
  }
}

// Impressionist strokes grow back from where they are seeded, but no
// further than the frame the switch started at: by the output time they
// have grown in (its past is its taper), and the frame is covered.
TEST(RenderSwitch, ImpressionistStrokesStartNoEarlierThanTheCatchUp) {
  Session run("voronoi");
  run.engine->step_until(40);
  const std::int64_t first = start_for(run, "impressionist", 40);
  run.switch_to("impressionist");
  const auto& style = static_cast<const live::ImpressionistStyle&>(run.style("impressionist"));
  const std::vector<live::Stroke> strokes = style.strokes();
  ASSERT_FALSE(strokes.empty());
  for (const live::Stroke& s : strokes) ASSERT_GE(s.first, first);
  EXPECT_GT(run.batch_at(30.0).size(), 5u + 11u * 50u) << "strokes drawn at the output time";
}

TEST(SummedAreas, VoronoiMosaicVoronoiKeepsTheTables) {
  Session run("voronoi"), all_along("voronoi");
  run.engine->step_until(20);
  ASSERT_TRUE(run.engine->cube().has_sums());
  EXPECT_EQ(run.engine->cube().sums_made(), 1);
  run.switch_to("mosaic");
  run.engine->step_until(30);
  run.switch_to("voronoi");
  EXPECT_EQ(run.engine->cube().sums_made(), 1) << "made once, never again on a switch";
  run.engine->step_until(45);
  all_along.engine->step_until(45);
  EXPECT_EQ(run.engine->cube().sums_made(), 1);
  EXPECT_EQ(run.batch_at(35.0), all_along.batch_at(35.0)) << "the tables started afresh in place read true";
}

// A switch asked for wakes the analysis thread waiting for a frame, so it
// starts at once, not with the next frame (a wake before the wait counts too).
TEST(FrameQueue, AWakeEndsTheWaitForAFrame) {
  live::FrameQueue queue;
  queue.wake();
  EXPECT_FALSE(queue.pop(std::chrono::hours(1))) << "returned at once, with no frame";
  std::thread waker([&] {
    std::this_thread::sleep_for(5ms);
    queue.wake();
  });
  EXPECT_FALSE(queue.pop(std::chrono::hours(1)));
  waker.join();
  EXPECT_FALSE(queue.pop(0ms)) << "a wake counts once";
}

// A source that hands over frames only as the test lets it.
class GatedSource final : public capture::FrameSource {
 public:
  explicit GatedSource(std::unique_ptr<capture::FrameSource> inner) : inner_(std::move(inner)) {}
  std::string open() override { return ""; }
  void close() override { inner_->close(); }
  capture::SourceInfo describe() const override { return inner_->describe(); }
  capture::NextResult next(std::chrono::milliseconds timeout) override {
    {
      std::unique_lock lock(mutex_);
      if (!ready_.wait_for(lock, timeout, [&] { return handed_ < allowed_; })) return {capture::NextStatus::timeout, {}, {}};
      ++handed_;
    }
    return inner_->next(timeout);
  }
  void allow(std::int64_t frames) {
    {
      std::lock_guard lock(mutex_);
      allowed_ = frames;
    }
    ready_.notify_all();
  }

 private:
  std::unique_ptr<capture::FrameSource> inner_;
  std::mutex mutex_;
  std::condition_variable ready_;
  std::int64_t allowed_ = 0, handed_ = 0;
};

// Reads, as the main thread does, every frame the cube holds (the frame
// ring's uploads) and, where every frame is analysed with everything, the
// analysis near the output time (the `--show analysis` overlay).
void read_as_the_main_thread(const live::VideoCube& cube, bool overlay) {
  const std::int64_t newest = cube.newest();
  if (newest < 0) return;
  std::uint64_t sum = 0;
  for (std::int64_t n = cube.oldest(); n <= newest; ++n)
    if (const capture::Frame frame = cube.frame(n); frame.valid()) sum += frame.pixels->rgb[0];
  if (overlay) {  // the frame nearest the output time, as the overlay picks it
    std::int64_t n = std::clamp(newest - kLookahead, cube.oldest(), newest);
    if (n == cube.oldest() && newest - cube.oldest() + 1 == cube.capacity()) n = std::min(n + 1, newest);
    const live::FrameAnalysis& a = cube.analysis(n);
    for (std::size_t i = 0; i < a.variance.size(); i += 97) sum += static_cast<std::uint64_t>(a.variance[i]);
    for (std::size_t i = 0; i < a.flow_forward.size(); i += 97) sum += static_cast<std::uint64_t>(std::abs(a.flow_forward[i].x));
  }
  EXPECT_GE(sum, 0u);
}

// Waits (a bounded while: a failure, not a measurement) until `done`,
// reading the cube meanwhile as the main thread would.
template <typename F>
bool eventually(F&& done, const live::VideoCube* cube = nullptr, bool overlay = false) {
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (!done()) {
    if (std::chrono::steady_clock::now() > deadline) return false;
    if (cube) read_as_the_main_thread(*cube, overlay);
    std::this_thread::sleep_for(2ms);
  }
  return true;
}

// Live, with the analysis thread: frames handed one at a time are each
// taken by the current style while a heavy switch is prepared between them,
// the switch takes effect, and the styles' frames run without gap.
TEST(LiveSwitch, EachFrameHandedIsTakenWhileTheSwitchIsPrepared) {
  auto gated = std::make_unique<GatedSource>(test::open_source(kSource, false));
  GatedSource& gate = *gated;
  Session run("counting", std::move(gated));
  run.engine->start();
  // Hands frame n over and waits until the analysis thread has stored it
  // (one at a time: the capture queue drops what the analysis has not taken).
  auto hand = [&](std::int64_t n) {
    gate.allow(n + 1);
    return eventually([&] { return run.engine->cube().newest() == n; }, &run.engine->cube());
  };
  std::int64_t n = 0;
  for (; n < 30; ++n) ASSERT_TRUE(hand(n));
  ASSERT_TRUE(eventually([&] { return run.counting.last() == 29; }));
  run.engine->request_style(run.index("voronoi"));
  for (; run.engine->active_style() != run.index("voronoi") && n < 200; ++n) {
    ASSERT_TRUE(hand(n)) << "frame " << n << " was not taken";
    ASSERT_TRUE(eventually([&] { return run.counting.last() == n || run.engine->active_style() != run.index("counting"); }))
        << "frame " << n << " was not ingested by the current style";
  }
  ASSERT_TRUE(eventually([&] { return run.engine->active_style() == run.index("voronoi"); }, &run.engine->cube()));
  run.engine->request_style(run.index("mosaic"));
  ASSERT_TRUE(eventually([&] { return run.engine->active_style() == run.index("mosaic"); }));
  for (const std::int64_t until = n + 30; n < until; ++n) ASSERT_TRUE(hand(n));
  run.engine->request_style(run.index("voronoi"));  // while no frame comes (a paused source)
  ASSERT_TRUE(eventually([&] { return run.engine->active_style() == run.index("voronoi"); }, &run.engine->cube()));
  for (const std::int64_t until = n + 10; n < until; ++n) ASSERT_TRUE(hand(n));
  run.engine->stop();
  const std::vector<std::int64_t> frames = run.counting.frames();
  for (std::size_t i = 1; i < frames.size(); ++i) ASSERT_EQ(frames[i], frames[i - 1] + 1) << "no gap, no repeat";
  EXPECT_EQ(run.engine->switch_summary().count, 3);
  EXPECT_EQ(run.engine->cube().sums_made(), 1);
  EXPECT_EQ(run.engine->dropped(), 0);
}

// `--show analysis`: every frame analysed with everything, so a switch
// analyses none again and the overlay's reads of the analysis near the
// output time never meet a write (ThreadSanitizer runs this).
TEST(LiveSwitch, TheOverlaysReadsMeetNoAnalysisAgain) {
  auto gated = std::make_unique<GatedSource>(test::open_source(kSource, false));
  GatedSource& gate = *gated;
  Session run("mosaic", std::move(gated), live::AnalysisNeeds::all());
  run.engine->start();
  const live::VideoCube& cube = run.engine->cube();
  auto hand = [&](std::int64_t n) {
    gate.allow(n + 1);
    return eventually([&] { return cube.newest() == n; }, &cube, true);
  };
  std::int64_t n = 0;
  for (; n < 30; ++n) ASSERT_TRUE(hand(n));
  for (const char* style : {"voronoi", "impressionist", "mondrian", "mosaic"}) {
    run.engine->request_style(run.index(style));
    for (const std::int64_t until = n + 5; n < until; ++n) ASSERT_TRUE(hand(n));
    ASSERT_TRUE(eventually([&] { return run.engine->active_style() == run.index(style); }, &cube, true)) << style;
  }
  run.engine->stop();
  EXPECT_EQ(run.engine->switch_summary().count, 4);
}

}  // namespace
}  // namespace cubism
