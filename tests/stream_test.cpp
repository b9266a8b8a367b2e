// Network video out and in, on loopback only: one `cubism render` (or
// `live`) sends synth:index with --stream-out (SRT, UDP, RTP), a second
// takes the stream as its input and renders it to PNGs, or a `live` in
// this process shows it; the index patterns must show the first's frames in
// order, and a sender restarted mid-stream an outage the receiver holds
// through and resumes after. Load-tolerant: nothing is timed; the receiver
// takes fewer frames than the sender sends, and waits for its first picture.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <thread>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <future>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "app/session.hpp"
#include "capture/network_source.hpp"
#include "render/output.hpp"
#include "render/render_target.hpp"
#include "render/stream_out.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

// The mosaic as one tile over the whole picture: output pixels are the input's.
const std::string kIdentity =
    " --style mosaic --set mosaic.grid_x=1 --set mosaic.grid_y=1 --set mosaic.scale=1 --set mosaic.scale.var=0"
    " --set mosaic.offset_x.var=0 --set mosaic.offset_y.var=0 --set mosaic.rotation.var=0 --set mosaic.zoom.var=0"
    " --set mosaic.time_offset.var=0 --set mosaic.texture=none";

// A port of this process's own, so runs side by side do not meet.
int port_for(int offset) { return 20000 + static_cast<int>(getpid() % 20000) + offset; }

std::string sender(const std::string& url, int frames, const std::string& out) {
  return "render --input 'synth:index?size=320x240&fps=25' --fps 25 --frames " + std::to_string(frames) + kIdentity +
         " --out " + out + " --stream-out '" + url + "'";
}

std::string receiver(const std::string& url, int frames, const std::string& out) {
  return "render --input '" + url + "' --frames " + std::to_string(frames) + kIdentity + " --out " + out;
}

// The index each PNG in `folder` shows, in frame order; -1 where none reads.
std::vector<std::int64_t> indices_in(const std::filesystem::path& folder) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(folder))
    if (entry.path().extension() == ".png") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  std::vector<std::int64_t> shown;
  for (const auto& file : files) {
    const capture::IndexReading reading = test::read_index(test::read_png(file));
    shown.push_back(reading.ok ? reading.rounded : -1);
  }
  return shown;
}

// The receiver's frames show the sender's in order: every one reads, none
// goes back, and together they move on (a frame lost on the way is a gap).
void expect_in_order(const std::vector<std::int64_t>& shown, std::size_t frames) {
  ASSERT_EQ(shown.size(), frames);
  for (std::size_t k = 0; k < shown.size(); ++k) {
    EXPECT_GE(shown[k], 0) << "frame " << k << " shows no index";
    if (k > 0) {
      EXPECT_GE(shown[k], shown[k - 1]) << "frame " << k << " went back";
    }
  }
  EXPECT_GE(shown.back() - shown.front(), static_cast<std::int64_t>(frames) / 2) << "the frames did not move on";
}

// StreamOutput to NetworkSource in one process: frame k (its index drawn)
// written at 25 fps, received on another thread; each received frame's
// index must come after the last, and the time from its write() to its
// arrival (encode, mux, the protocol, demux, decode) is printed: the
// latency the network link adds (docs: NEXT-stream.md). Nothing timed is asserted.
void measure_link(const std::string& send_url, const std::string& receive_url, const char* name) {
  constexpr int kFrames = 125;
  using Clock = std::chrono::steady_clock;
  std::vector<std::int64_t> sent_ns(kFrames, 0);
  std::atomic<bool> sending{true};
  std::vector<double> latency_ms;
  std::vector<std::int64_t> received;
  std::thread receiver_thread([&] {
    capture::SourceOptions options;
    capture::NetworkSource source(receive_url, options);
    if (!source.open().empty()) return;
    while (sending || received.size() < 5) {
      capture::NextResult next = source.next(std::chrono::milliseconds(100));
      if (next.status != capture::NextStatus::frame) {
        if (!sending) break;
        continue;
      }
      const capture::IndexReading reading = test::read_index(*next.frame.pixels);
      if (!reading.ok || reading.rounded < 0 || reading.rounded >= kFrames) continue;
      received.push_back(reading.rounded);
      const std::int64_t at = sent_ns[static_cast<std::size_t>(reading.rounded)];
      if (reading.rounded >= 25) latency_ms.push_back(static_cast<double>(next.frame.capture_time_ns - at) / 1e6);
    }
  });
  render::StreamOutput out(send_url, false);
  ASSERT_TRUE(out.begin(render::OutputFormat{320, 240, 25.0}).ok());
  capture::PixelBuffer frame;
  frame.resize(320, 240);
  const Clock::time_point start = Clock::now();
  for (int k = 0; k < kFrames; ++k) {
    std::this_thread::sleep_until(start + std::chrono::milliseconds(40 * k));
    capture::draw_index_pattern(k, frame);
    sent_ns[static_cast<std::size_t>(k)] =
        std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
    (void)out.write(frame, k);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the last frames on their way
  sending = false;
  receiver_thread.join();
  (void)out.finish();
  ASSERT_GE(received.size(), 25u) << name;
  for (std::size_t k = 1; k < received.size(); ++k) EXPECT_GT(received[k], received[k - 1]) << name << " " << k;
  std::sort(latency_ms.begin(), latency_ms.end());
  if (!latency_ms.empty())
    std::printf("%s: %zu frames received of %d; write to arrival: median %.1f ms, p95 %.1f ms\n", name, received.size(),
                kFrames, latency_ms[latency_ms.size() / 2], latency_ms[latency_ms.size() * 95 / 100]);
}

TEST(StreamLatency, Srt) {
  const std::string url = "srt://127.0.0.1:" + std::to_string(port_for(4));
  measure_link(url + "?mode=listener", url + "?mode=caller", "SRT (latency 120 ms, libsrt's default)");
}

TEST(StreamLatency, SrtShortLatency) {
  const std::string url = "srt://127.0.0.1:" + std::to_string(port_for(5));
  measure_link(url + "?mode=listener&latency=20000", url + "?mode=caller&latency=20000", "SRT (latency 20 ms)");
}

TEST(StreamLatency, Udp) {
  const std::string url = "udp://127.0.0.1:" + std::to_string(port_for(6));
  measure_link(url, url, "UDP");
}

TEST(StreamUrl, ChecksTheScheme) {
  EXPECT_EQ(render::check_stream_url("srt://127.0.0.1:9000?mode=listener"), "");
  EXPECT_EQ(render::check_stream_url("udp://239.0.0.1:1234"), "");
  EXPECT_EQ(render::check_stream_url("rtp://10.0.0.2:5004"), "");
  EXPECT_NE(render::check_stream_url("http://x:80"), "");
  EXPECT_NE(render::check_stream_url("srt://127.0.0.1"), "");
  EXPECT_NE(render::check_stream_url("udp://127.0.0.1:0"), "");
  EXPECT_NE(render::check_stream_url("udp://127.0.0.1:65536"), "");
  EXPECT_NE(render::check_stream_url("udp://127.0.0.1:99999999999999999999"), "");
  EXPECT_EQ(render::check_stream_url("udp://127.0.0.1:65535"), "");
  EXPECT_NE(render::check_stream_url("udp://host:port"), "");
  EXPECT_TRUE(capture::is_network_uri("rtsp://camera/stream"));
  EXPECT_FALSE(capture::is_network_uri("clips/a.mp4"));
}

TEST(Stream, ABadUrlIsRefusedWithOneLine) {
  test::TempFolder folder("stream-bad");
  const test::CommandResult run =
      test::run_cubism("render --input 'synth:index?frames=2' --out " + (folder.path() / "f").string() +
                       "/ --stream-out http://127.0.0.1:1");
  EXPECT_EQ(run.status, 2) << run.output;
  EXPECT_NE(run.output.find("--stream-out \"http://127.0.0.1:1\""), std::string::npos) << run.output;
}

// render as an SRT listener with no caller gives up after --stream-wait,
// status 1 and one line; an SRT caller with no listener likewise.
TEST(Stream, NoPeerWithinTheWaitIsAFailure) {
  test::TempFolder folder("stream-wait");
  const std::string url = "srt://127.0.0.1:" + std::to_string(port_for(9));
  const test::CommandResult listener =
      test::run_cubism(sender(url + "?mode=listener", 5, (folder.path() / "a").string() + "/") + " --stream-wait 1");
  EXPECT_EQ(listener.status, 1) << listener.output;
  EXPECT_NE(listener.output.find("no caller came within 1 s (--stream-wait)"), std::string::npos) << listener.output;
  const test::CommandResult caller =
      test::run_cubism(sender(url + "?mode=caller", 5, (folder.path() / "b").string() + "/") + " --stream-wait 1");
  EXPECT_EQ(caller.status, 1) << caller.output;
  EXPECT_NE(caller.output.find("no listener answered within 1 s (--stream-wait)"), std::string::npos) << caller.output;
}

TEST(Stream, SrtListenerToCaller) {
  test::TempFolder folder("stream-srt");
  const int port = port_for(0);
  const std::string sent = (folder.path() / "sent").string() + "/", got = (folder.path() / "got").string() + "/";
  // The sender listens and waits for its caller before its first frame.
  auto sending = std::async(std::launch::async, [&] {
    return test::run_cubism(sender("srt://127.0.0.1:" + std::to_string(port) + "?mode=listener", 100, sent));
  });
  const test::CommandResult received =
      test::run_cubism(receiver("srt://127.0.0.1:" + std::to_string(port) + "?mode=caller", 30, got));
  const test::CommandResult send = sending.get();
  ASSERT_EQ(received.status, 0) << received.output;
  EXPECT_EQ(send.status, 0) << send.output;
  const std::vector<std::int64_t> shown = indices_in(got);
  expect_in_order(shown, 30);
  // The caller was there from the sender's first frame: it shows it (the
  // packets its probe read are kept and decoded first).
  EXPECT_EQ(shown.front(), 0);
  // SRT resends what is lost: not one frame is missing.
  for (std::size_t k = 1; k < shown.size(); ++k) EXPECT_EQ(shown[k], shown[0] + static_cast<std::int64_t>(k)) << k;
  std::string said;
  for (std::int64_t index : shown) said += std::to_string(index) + " ";
  std::printf("SRT: received %s\n", said.c_str());
}

// `live` sends (the show starts at once; its listener takes the caller when
// it comes), `render` receives: the frames in order.
TEST(Stream, LiveSendsOverSrt) {
  ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
  test::TempFolder folder("stream-live");
  const std::string url = "srt://127.0.0.1:" + std::to_string(port_for(7));
  const std::string got = (folder.path() / "got").string() + "/";
  auto sending = std::async(std::launch::async, [&] {
    return test::run_cubism("live --input 'synth:index?size=320x240&fps=25' --fps 25 --frames 250 --no-panel" +
                            kIdentity + " --stream-out '" + url + "?mode=listener'");
  });
  const test::CommandResult received = test::run_cubism(receiver(url + "?mode=caller", 30, got));
  const test::CommandResult send = sending.get();
  ASSERT_EQ(received.status, 0) << received.output;
  EXPECT_EQ(send.status, 0) << send.output;
  const std::vector<std::int64_t> shown = indices_in(got);
  expect_in_order(shown, 30);  // live may hold or skip a frame of its own under load: in order, not every one
}

// What a `live` receiver showed of a sender restarted mid-stream.
struct LiveReception {
  app::SessionResult result;
  std::vector<std::vector<std::int64_t>> runs;  // the readable frames' indices, cut where one goes back
  std::size_t stills_between = 0;               // frames between the runs that show the outage still
  std::size_t unreadable = 0;                    // frames within a run that are neither an index nor the still
  std::string said;                              // every frame: its index, S (the still) or ? (neither)
};

// `live` (headless, in this process, as a show is paced) takes `receive_url`
// as its input, with a green --outage-still; a `render` sends synth:index to
// `send_url` for 7 s, stops, and 3 s later a second `render` sends (8 s) from frame
// 0 again. The receiver stops 25 frames into the second sender's (or after
// 80 s). Each `render` waits up to a minute for its peer (--stream-wait).
LiveReception live_receives_a_restart(const std::string& send_url, const std::string& receive_url,
                                      const std::filesystem::path& folder) {
  capture::PixelBuffer green;
  green.resize(320, 240);
  for (std::size_t i = 0; i < green.rgb.size(); i += 3) {
    green.rgb[i] = 20;
    green.rgb[i + 1] = 200;
    green.rgb[i + 2] = 40;
  }
  const std::filesystem::path still = folder / "still.png";
  EXPECT_EQ(render::write_png(green, still), "");
  auto is_still = [&](const capture::PixelBuffer& image) {
    if (image.rgb.size() != green.rgb.size()) return false;
    double sum = 0.0;
    for (std::size_t i = 0; i < image.rgb.size(); ++i) sum += std::abs(image.rgb[i] - green.rgb[i]);
    return sum / static_cast<double>(image.rgb.size()) < 2.0;
  };
  auto sending = std::async(std::launch::async, [&] {
    const test::CommandResult first =
        test::run_cubism(sender(send_url, 175, (folder / "a").string() + "/") + " --stream-wait 60");
    std::this_thread::sleep_for(std::chrono::seconds(3));
    const test::CommandResult second =
        test::run_cubism(sender(send_url, 200, (folder / "b").string() + "/") + " --stream-wait 60");
    return std::pair{first, second};
  });
  app::SessionOptions o;
  o.input = receive_url;
  o.window = false;
  o.fps = 25;
  o.frames = 2000;
  o.lookahead = 3;
  o.presets_folder = "/nonexistent";
  o.osc_port = -1;
  o.oscquery_port = -1;
  o.outage_still = still.string();
  o.style = "mosaic";
  o.sets = {"mosaic.grid_x=1", "mosaic.grid_y=1", "mosaic.scale=1", "mosaic.scale.var=0", "mosaic.offset_x.var=0",
            "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0", "mosaic.time_offset.var=0",
            "mosaic.texture=none"};
  LiveReception got;
  std::int64_t last = -1;
  std::size_t stills = 0, unread = 0;  // since the last frame that showed an index
  got.result = app::run_live(o, [&](app::FrameReport& r) {
    const capture::PixelBuffer picture = r.target->read_back();
    const capture::IndexReading reading = test::read_index(picture);
    if (is_still(picture)) {
      ++stills;
      got.said += "S ";
      return;
    }
    if (!reading.ok || reading.rounded < 0) {  // a blend of the still and an index: on the way to or from the still
      ++unread;
      got.said += "? ";
      return;
    }
    got.said += std::to_string(reading.rounded) + " ";
    if (got.runs.empty() || reading.rounded < last) {
      if (!got.runs.empty()) got.stills_between += stills;
      got.runs.emplace_back();
    } else {
      got.unreadable += unread;  // within a run
    }
    stills = unread = 0;
    got.runs.back().push_back(reading.rounded);
    last = reading.rounded;
    if (got.runs.size() >= 2 && got.runs.back().size() >= 25) r.quit = true;
  });
  const auto [first, second] = sending.get();
  EXPECT_EQ(first.status, 0) << first.output;
  EXPECT_EQ(second.status, 0) << second.output;
  return got;
}

// The receiver showed the first sender's frames in order, held through the
// outage (the stream lost, counted as a camera's outage, the outage still
// faded in), called again and showed the second sender's frames in order.
void expect_held_and_resumed(const LiveReception& got) {
  ASSERT_EQ(got.result.exit_code, 0) << got.result.error;
  std::printf("live received: %s\n", got.said.c_str());
  ASSERT_EQ(got.runs.size(), 2u) << "expected the first sender's frames, then the second's: " << got.said;
  EXPECT_GE(got.runs[0].size(), 5u) << got.said;
  EXPECT_GE(got.runs[1].size(), 25u) << got.said;
  // Each run moves on (the first's last frame held through the outage; the second's taken as it comes).
  auto distinct = [](std::vector<std::int64_t> run) {
    return static_cast<std::size_t>(std::unique(run.begin(), run.end()) - run.begin());
  };
  EXPECT_GE(distinct(got.runs[0]), 2u) << got.said;
  EXPECT_GE(distinct(got.runs[1]), 10u) << got.said;
  EXPECT_GT(got.stills_between, 0u) << "the outage still, between the senders: " << got.said;
  EXPECT_GE(got.result.stats.camera_outages, 1) << "the stream's loss counts as an outage";
  EXPECT_EQ(got.unreadable, 0u) << "frames within a run show their index: " << got.said;
}

// The sender restarted mid-stream (its frames numbered from 0 again): the
// live receiver holds through the outage, calls again and resumes.
TEST(Stream, SrtSenderRestartedLiveHoldsAndResumes) {
  test::TempFolder folder("stream-srt-restart");
  const std::string url = "srt://127.0.0.1:" + std::to_string(port_for(3));
  expect_held_and_resumed(live_receives_a_restart(url + "?mode=listener", url + "?mode=caller", folder.path()));
}

TEST(Stream, UdpSenderRestartedLiveHoldsAndResumes) {
  test::TempFolder folder("stream-udp-restart");
  const std::string url = "udp://127.0.0.1:" + std::to_string(port_for(8));
  expect_held_and_resumed(live_receives_a_restart(url, url, folder.path()));
}

TEST(Stream, RtpSenderRestartedLiveHoldsAndResumes) {
  test::TempFolder folder("stream-rtp-restart");
  const std::string url = "rtp://127.0.0.1:" + std::to_string(port_for(10) & ~1);  // RTP: an even port
  expect_held_and_resumed(live_receives_a_restart(url, url, folder.path()));
}

TEST(Stream, Udp) {
  test::TempFolder folder("stream-udp");
  const std::string url = "udp://127.0.0.1:" + std::to_string(port_for(1));
  const std::string sent = (folder.path() / "sent").string() + "/", got = (folder.path() / "got").string() + "/";
  // The receiver first (it binds the port and waits for a keyframe), then the sender.
  auto receiving = std::async(std::launch::async, [&] { return test::run_cubism(receiver(url, 30, got)); });
  const test::CommandResult send = test::run_cubism(sender(url, 200, sent));
  const test::CommandResult received = receiving.get();
  EXPECT_EQ(send.status, 0) << send.output;
  ASSERT_EQ(received.status, 0) << received.output;
  expect_in_order(indices_in(got), 30);
}

// A render with an input bank (--input given twice) streams too, paced
// as the one-scene render: what it shows (input 0) arrives in order.
TEST(Stream, RenderBankStreams) {
  test::TempFolder folder("stream-bank");
  const std::string url = "udp://127.0.0.1:" + std::to_string(port_for(12));
  const std::string got = (folder.path() / "got").string() + "/";
  auto receiving = std::async(std::launch::async, [&] { return test::run_cubism(receiver(url, 30, got)); });
  const test::CommandResult send = test::run_cubism(
      "render --input 'synth:index?size=320x240&fps=25' --input 'synth:ball?size=320x240&fps=25' --fps 25 --frames 200" +
      kIdentity + " --out " + (folder.path() / "sent").string() + "/ --stream-out '" + url + "' --stats " +
      (folder.path() / "stats.json").string());
  const test::CommandResult received = receiving.get();
  EXPECT_EQ(send.status, 0) << send.output;
  ASSERT_EQ(received.status, 0) << received.output;
  expect_in_order(indices_in(got), 30);
  std::ifstream stats(folder.path() / "stats.json");
  const nlohmann::json json = nlohmann::json::parse(stats, nullptr, false);
  ASSERT_TRUE(json.contains("stream_out")) << json.dump();
  EXPECT_EQ(json["stream_out"]["written"], 200) << "render waits for its stream: every frame sent";
  EXPECT_EQ(json["stream_out"]["dropped"], 0);
  EXPECT_EQ(json["frame_interval_ms"]["samples"], 199);
}

TEST(Stream, RtpWithoutSdp) {
  test::TempFolder folder("stream-rtp");
  const std::string url = "rtp://127.0.0.1:" + std::to_string(port_for(2) & ~1);  // RTP: an even port
  const std::string sent = (folder.path() / "sent").string() + "/", got = (folder.path() / "got").string() + "/";
  auto receiving = std::async(std::launch::async, [&] { return test::run_cubism(receiver(url, 30, got)); });
  const test::CommandResult send = test::run_cubism(sender(url, 200, sent));
  const test::CommandResult received = receiving.get();
  EXPECT_EQ(send.status, 0) << send.output;
  ASSERT_EQ(received.status, 0) << received.output;
  expect_in_order(indices_in(got), 30);
}

}  // namespace
}  // namespace cubism
