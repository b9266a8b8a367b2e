// Network video out and in, on loopback only: one `cubism render` sends
// synth:index with --stream-out (SRT, UDP, RTP), a second takes the stream
// as its input and renders it to PNGs, whose index patterns must show the
// first's frames in order. Load-tolerant: nothing is timed; the receiver
// takes fewer frames than the sender sends, and waits for its first picture.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <thread>
#include <cstdio>
#include <filesystem>
#include <future>
#include <string>
#include <vector>

#include "capture/network_source.hpp"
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
    if (k > 0) EXPECT_GE(shown[k], shown[k - 1]) << "frame " << k << " went back";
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
  // The caller was there from the sender's first frame: it starts near the
  // beginning (the packets its probe read, about a second, are not kept: nobuffer).
  EXPECT_LE(shown.front(), 50);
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

// The sender restarted mid-stream (its frames numbered from 0 again): the
// receiver holds through the outage, calls again and resumes. Its frames are
// two runs, each in order: the first sender's, then the second's.
TEST(Stream, SrtSenderRestartedTheReceiverResumes) {
  test::TempFolder folder("stream-srt-restart");
  const std::string url = "srt://127.0.0.1:" + std::to_string(port_for(3));
  const std::string got = (folder.path() / "got").string() + "/";
  auto sending = std::async(std::launch::async, [&] {
    const test::CommandResult first = test::run_cubism(sender(url + "?mode=listener", 75, (folder.path() / "a").string() + "/"));
    const test::CommandResult second = test::run_cubism(sender(url + "?mode=listener", 150, (folder.path() / "b").string() + "/"));
    return std::pair{first, second};
  });
  const test::CommandResult received = test::run_cubism(receiver(url + "?mode=caller", 90, got));
  const auto [first, second] = sending.get();
  ASSERT_EQ(received.status, 0) << received.output;
  EXPECT_EQ(first.status, 0) << first.output;
  EXPECT_EQ(second.status, 0) << second.output;
  const std::vector<std::int64_t> shown = indices_in(got);
  ASSERT_EQ(shown.size(), 90u);
  std::size_t restarts = 0;
  for (std::size_t k = 0; k < shown.size(); ++k) {
    EXPECT_GE(shown[k], 0) << "frame " << k << " shows no index";
    if (k > 0 && shown[k] < shown[k - 1]) ++restarts;
  }
  EXPECT_EQ(restarts, 1u) << "expected the first sender's frames, then the second's";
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
