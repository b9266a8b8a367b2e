// Network video out and in, on loopback only: one `cubism render` sends
// synth:index with --stream-out (SRT, UDP, RTP), a second takes the stream
// as its input and renders it to PNGs, whose index patterns must show the
// first's frames in order. Load-tolerant: nothing is timed; the receiver
// takes fewer frames than the sender sends, and waits for its first picture.
#include <gtest/gtest.h>

#include <unistd.h>

#include <algorithm>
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
