// Network video out (--stream-out) and in, on loopback, three figures:
//
// 1. link: what the link adds, from StreamOutput::write() of a frame
//    (synth:index's pattern, 320x240 at 25 fps) to the same frame decoded
//    by a NetworkSource on another thread (encode, mux, the protocol,
//    demux, decode, RGB): UDP, RTP, SRT at libsrt's default latency
//    (120 ms) and at latency=20000 (20 ms).
// 2. loop: what --stream-out costs the frame loop: `live`, headless,
//    synth:index 640x360 at 30 fps, mosaic as one tile, 300 frames, without
//    a stream, with --stream-out udp:// and with an SRT listener, each
//    stream decoded by a receiver in this process (on the same cores, as a
//    second show on the machine would). The figure: the interval between
//    presented frames (--stats' frame_interval_ms), p95. The cases
//    alternate, --rounds times each, so the machine's load falls on all.
// 3. show: a frame through a whole show: this process sends frame k (its
//    index drawn) over UDP at 25 fps; a headless `live` (in this process,
//    its own threads) takes it as its input and streams what it shows over
//    UDP; a NetworkSource here reads the index back. Send to arrival, as a
//    second show or a projector fed by the stream would see it: two UDP
//    links, the live show's decode, capture queue, look-ahead (--lookahead
//    frames at 25 fps, the most of it), analysis, draw, read-back and
//    encode. It does not include a camera's exposure and USB transfer or a
//    display's scan-out (no glass here): add the camera's and the
//    projector's own latency for glass to glass.
//
// usage: stream_bench [--rounds N] [--only link|loop|show] [--json FILE] (--help)
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

extern "C" {
#include <libavutil/log.h>
}

#include "app/session.hpp"
#include "capture/network_source.hpp"
#include "capture/synthetic_source.hpp"
#include "render/stream_out.hpp"

namespace {

using namespace cubism;
using Clock = std::chrono::steady_clock;

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count();
}

struct Spread {
  std::size_t samples = 0;
  double median = 0.0, p95 = 0.0, max = 0.0;
};

Spread spread_of(std::vector<double> values) {
  Spread s;
  s.samples = values.size();
  if (values.empty()) return s;
  std::sort(values.begin(), values.end());
  s.median = values[values.size() / 2];
  s.p95 = values[std::min(values.size() - 1, values.size() * 95 / 100)];
  s.max = values.back();
  return s;
}

// Reads the index pattern of every picture from `url` until `stop`; for
// each index read the first time, its arrival (steady clock, ns).
class IndexReceiver {
 public:
  IndexReceiver(std::string url, std::int64_t most_index)
      : arrivals_(static_cast<std::size_t>(most_index), -1), thread_([this, url] { run(url); }) {}
  ~IndexReceiver() { stop(); }
  void stop() {
    stopping_ = true;
    if (thread_.joinable()) thread_.join();
  }
  // Arrival of index k (-1: never), after stop().
  const std::vector<std::int64_t>& arrivals() const { return arrivals_; }
  std::int64_t frames() const { return frames_; }

 private:
  void run(const std::string& url) {
    capture::SourceOptions options;
    capture::NetworkSource source(url, options);
    if (!source.open().empty()) return;
    while (!stopping_) {
      capture::NextResult next = source.next(std::chrono::milliseconds(100));
      if (next.status != capture::NextStatus::frame) continue;
      ++frames_;
      const capture::PixelBuffer& picture = *next.frame.pixels;
      const capture::IndexReading reading =
          capture::read_index_pattern(picture.rgb.data(), picture.width, picture.height, picture.width * 3, false);
      if (!reading.ok || reading.rounded < 0 || reading.rounded >= static_cast<std::int64_t>(arrivals_.size())) continue;
      std::int64_t& at = arrivals_[static_cast<std::size_t>(reading.rounded)];
      if (at < 0) at = next.frame.capture_time_ns;
    }
  }

  std::vector<std::int64_t> arrivals_;
  std::atomic<bool> stopping_{false};
  std::int64_t frames_ = 0;
  std::thread thread_;
};

// Frames 0..n-1 of the index pattern written to `out` at `fps`; each one's write time.
std::vector<std::int64_t> send_indices(render::StreamOutput& out, int width, int height, double fps, int n,
                                       const std::function<bool()>& go_on = [] { return true; }) {
  std::vector<std::int64_t> sent(static_cast<std::size_t>(n), -1);
  capture::PixelBuffer frame;
  frame.resize(width, height);
  const Clock::time_point start = Clock::now();
  for (int k = 0; k < n && go_on(); ++k) {
    std::this_thread::sleep_until(start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(k / fps)));
    capture::draw_index_pattern(k, frame);
    sent[static_cast<std::size_t>(k)] = now_ns();
    (void)out.write(frame, k);
  }
  return sent;
}

// Arrival minus send, in ms, of the frames from `first` on that arrived.
Spread latency_of(const std::vector<std::int64_t>& sent, const std::vector<std::int64_t>& arrived, std::size_t first,
                  std::size_t& received) {
  std::vector<double> ms;
  received = 0;
  for (std::size_t k = 0; k < sent.size() && k < arrived.size(); ++k) {
    if (arrived[k] < 0 || sent[k] < 0) continue;
    ++received;
    if (k >= first) ms.push_back(static_cast<double>(arrived[k] - sent[k]) / 1e6);
  }
  return spread_of(ms);
}

nlohmann::json link_case(const char* name, const std::string& send_url, const std::string& receive_url) {
  constexpr int kFrames = 150;
  IndexReceiver receiver(receive_url, kFrames);
  render::StreamOutput out(send_url, false);
  if (!out.begin(render::OutputFormat{320, 240, 25.0}).ok()) return {{"case", name}, {"error", "begin failed"}};
  const std::vector<std::int64_t> sent = send_indices(out, 320, 240, 25.0, kFrames);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the last frames on their way
  receiver.stop();
  (void)out.finish();
  std::size_t received = 0;
  const Spread s = latency_of(sent, receiver.arrivals(), 25, received);  // the first second left out (the joining)
  std::printf("link %-26s %3zu of %d frames; write to decoded: median %6.1f ms, p95 %6.1f ms, max %6.1f ms\n", name,
              received, kFrames, s.median, s.p95, s.max);
  return {{"case", name}, {"frames", kFrames}, {"received", received}, {"median_ms", s.median}, {"p95_ms", s.p95},
          {"max_ms", s.max}};
}

app::SessionOptions live_options() {
  app::SessionOptions o;
  o.window = false;
  o.presets_folder = "/nonexistent";
  o.osc_port = -1;
  o.oscquery_port = -1;
  o.style = "mosaic";
  o.sets = {"mosaic.grid_x=1", "mosaic.grid_y=1", "mosaic.scale=1", "mosaic.scale.var=0", "mosaic.offset_x.var=0",
            "mosaic.offset_y.var=0", "mosaic.rotation.var=0", "mosaic.zoom.var=0", "mosaic.time_offset.var=0",
            "mosaic.texture=none"};
  return o;
}

struct LoopFigures {
  app::SessionStats stats;
  std::int64_t received = 0;
  bool ok = false;
};

// `live` at 30 fps for 300 frames, streaming to `send_url` ("" none), a receiver on `receive_url`.
LoopFigures loop_case(const std::string& send_url, const std::string& receive_url) {
  app::SessionOptions o = live_options();
  o.input = "synth:index?size=640x360&fps=30";
  o.fps = 30;
  o.frames = 300;
  o.stream_out = send_url;
  LoopFigures f;
  std::unique_ptr<IndexReceiver> receiver;
  if (!receive_url.empty()) receiver = std::make_unique<IndexReceiver>(receive_url, 100000);
  const app::SessionResult result = app::run_live(o);
  if (receiver) {
    receiver->stop();
    f.received = receiver->frames();
  }
  f.ok = result.exit_code == 0;
  if (!f.ok) std::fprintf(stderr, "stream_bench: live: %s\n", result.error.c_str());
  f.stats = result.stats;
  return f;
}

// A frame sent into a live show and read back from its stream.
nlohmann::json show_case(int lookahead, int in_port, int out_port) {
  constexpr int kFrames = 250;  // 10 s at 25 fps
  const std::string in_url = "udp://127.0.0.1:" + std::to_string(in_port);
  const std::string out_url = "udp://127.0.0.1:" + std::to_string(out_port);
  std::atomic<bool> sending{true};
  std::vector<std::int64_t> sent;
  IndexReceiver receiver(out_url, kFrames);
  // The show's input is sent before the show opens it (its open waits for a first picture).
  std::thread feeder([&] {
    render::StreamOutput into_show(in_url, false);
    if (!into_show.begin(render::OutputFormat{320, 240, 25.0}).ok()) return;
    sent = send_indices(into_show, 320, 240, 25.0, kFrames, [&] { return sending.load(); });
    (void)into_show.finish();
  });
  app::SessionOptions o = live_options();
  o.input = in_url;
  o.fps = 25;
  o.frames = kFrames - 50;  // it starts after the feeder, and ends before it
  o.lookahead = lookahead;
  o.stream_out = out_url;
  const app::SessionResult result = app::run_live(o);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  sending = false;
  feeder.join();
  receiver.stop();
  std::size_t received = 0;
  const Spread s = latency_of(sent, receiver.arrivals(), 50, received);
  std::printf("show, --lookahead %2d: %3zu frames back of %d sent; sent to decoded from the show's stream: median %6.1f ms, "
              "p95 %6.1f ms (%s)\n",
              lookahead, received, kFrames, s.median, s.p95, result.exit_code == 0 ? "ok" : result.error.c_str());
  return {{"case", "show"}, {"lookahead", lookahead}, {"received", received}, {"median_ms", s.median},
          {"p95_ms", s.p95}, {"max_ms", s.max}};
}

}  // namespace

int main(int argc, char** argv) {
  int rounds = 3;
  std::string json_path;
  CLI::App cli{"--stream-out on loopback: the link's latency, the frame loop's interval with and without, a show's."};
  cli.add_option("--rounds", rounds, "runs of each frame-loop case")->capture_default_str()->check(CLI::PositiveNumber);
  cli.add_option("--json", json_path, "write the figures here");
  std::string only;
  cli.add_option("--only", only, "one part: link, loop or show")->check(CLI::IsMember({"link", "loop", "show"}));
  CLI11_PARSE(cli, argc, argv);
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  av_log_set_level(AV_LOG_QUIET);  // x264's summaries, a joining decoder's complaints
  const int base = 30000 + static_cast<int>(getpid() % 1000) * 20;  // ports of this run's own
  nlohmann::json results = nlohmann::json::array();
  int status = 0;

  const std::string udp = "udp://127.0.0.1:" + std::to_string(base);
  const std::string rtp = "rtp://127.0.0.1:" + std::to_string(base + 2);
  const std::string srt = "srt://127.0.0.1:" + std::to_string(base + 4);
  const std::string srt20 = "srt://127.0.0.1:" + std::to_string(base + 6);
  if (only.empty() || only == "link") {
    results.push_back(link_case("UDP", udp, udp));
    results.push_back(link_case("RTP", rtp, rtp));
    results.push_back(link_case("SRT (latency 120 ms)", srt + "?mode=listener", srt + "?mode=caller"));
    results.push_back(link_case("SRT (latency=20000)", srt20 + "?mode=listener&latency=20000",
                                srt20 + "?mode=caller&latency=20000"));
  }

  struct LoopCase {
    const char* name;
    std::string send, receive;
    std::vector<double> p95;
  };
  const std::string loop_udp = "udp://127.0.0.1:" + std::to_string(base + 8);
  const std::string loop_srt = "srt://127.0.0.1:" + std::to_string(base + 10);
  std::vector<LoopCase> cases = {{"none", "", "", {}},
                                 {"udp", loop_udp, loop_udp, {}},
                                 {"srt", loop_srt + "?mode=listener&latency=20000", loop_srt + "?mode=caller&latency=20000", {}}};
  const bool loop = only.empty() || only == "loop";
  for (int round = 0; loop && round < rounds && status == 0; ++round) {
    for (LoopCase& c : cases) {
      const LoopFigures f = loop_case(c.send, c.receive);
      if (!f.ok) {
        status = 1;
        break;
      }
      const app::SessionStats& s = f.stats;
      c.p95.push_back(s.frame_interval_p95_ms);
      std::printf("loop %-4s round %d: interval median %6.2f ms, p95 %6.2f ms, max %6.1f ms; %lld missed deadlines; "
                  "stream %lld written, %lld dropped; the receiver decoded %lld\n",
                  c.name, round, s.frame_interval_median_ms, s.frame_interval_p95_ms, s.frame_interval_max_ms,
                  static_cast<long long>(s.missed_deadlines), static_cast<long long>(s.stream_out_written),
                  static_cast<long long>(s.stream_out_dropped), static_cast<long long>(f.received));
      results.push_back({{"case", std::string("loop ") + c.name}, {"round", round},
                         {"interval_median_ms", s.frame_interval_median_ms}, {"interval_p95_ms", s.frame_interval_p95_ms},
                         {"interval_max_ms", s.frame_interval_max_ms}, {"missed_deadlines", s.missed_deadlines},
                         {"stream_written", s.stream_out_written}, {"stream_dropped", s.stream_out_dropped},
                         {"received", f.received}});
    }
  }
  if (loop && status == 0) {
    auto median = [](std::vector<double> v) {
      std::sort(v.begin(), v.end());
      return v[v.size() / 2];
    };
    std::printf("loop interval p95 (median of %d rounds): none %.2f ms, udp %.2f ms (%+.2f), srt %.2f ms (%+.2f)\n", rounds,
                median(cases[0].p95), median(cases[1].p95), median(cases[1].p95) - median(cases[0].p95),
                median(cases[2].p95), median(cases[2].p95) - median(cases[0].p95));
  }

  if ((only.empty() || only == "show") && status == 0) {
    results.push_back(show_case(10, base + 12, base + 14));
    results.push_back(show_case(2, base + 16, base + 18));
  }
  if (!json_path.empty()) std::ofstream(json_path) << results.dump(2) << "\n";
  return status;
}
