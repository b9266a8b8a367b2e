// Shows across machines (`live --osc-forward HOST:PORT`): two `cubism live`
// instances on loopback, each a process of its own with a window (an X
// server: the suite's Xvfb), compared through their control logs
// (--record-controls).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <lo/lo.h>
#include <nlohmann/json.hpp>

#include "app/install_config.hpp"
#include "test_support.hpp"

namespace {

using namespace cubism;

int free_udp_port() {
  const int s = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in where{};
  where.sin_family = AF_INET;
  where.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::bind(s, reinterpret_cast<sockaddr*>(&where), sizeof where);
  socklen_t length = sizeof where;
  ::getsockname(s, reinterpret_cast<sockaddr*>(&where), &length);
  ::close(s);
  return ntohs(where.sin_port);
}

// One `cubism live` in the background, its output into `output`; waited for (or ended) by its pid.
struct LiveInstance {
  pid_t pid = -1;
  LiveInstance(const std::string& arguments, const std::filesystem::path& output) {
    const std::string command = "exec " + std::string(CUBISM_BINARY) + " live " + arguments + " > '" +
                                output.string() + "' 2>&1";
    pid = ::fork();
    if (pid == 0) {
      ::execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
  }
  // Its exit status; ended (SIGTERM) if it is not done within `seconds`.
  int wait(int seconds) {
    for (int i = 0; i < seconds * 10; ++i) {
      int status = 0;
      if (::waitpid(pid, &status, WNOHANG) == pid) {
        pid = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ::kill(pid, SIGTERM);
    int status = 0;
    ::waitpid(pid, &status, 0);
    pid = -1;
    return -2;
  }
  ~LiveInstance() {
    if (pid > 0) wait(0);
  }
};

// A control log's lines, each with the number of frames presented before it.
struct LogLine {
  nlohmann::json json;
  int frame = 0;
};

std::vector<LogLine> read_log(const std::filesystem::path& path) {
  std::vector<LogLine> lines;
  std::ifstream in(path);
  std::string text;
  int frames = 0;
  while (std::getline(in, text)) {
    if (text.empty()) continue;
    const auto json = nlohmann::json::parse(text, nullptr, false);
    if (json.is_discarded()) continue;  // (a line cut short by the end of the run)
    if (json.value("source", "") == "frame") {
      ++frames;
      continue;
    }
    lines.push_back({json, frames});
  }
  return lines;
}

int frames_in(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::string text;
  int frames = 0;
  while (std::getline(in, text))
    if (text.find("\"frame\"}") != std::string::npos) ++frames;
  return frames;
}

// Waits (at most a minute: the machine may be loaded) until the log holds `frames` frames.
bool wait_for_frames(const std::filesystem::path& path, int frames) {
  for (int i = 0; i < 600; ++i) {
    if (frames_in(path) >= frames) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  return false;
}

std::vector<LogLine> params_named(const std::vector<LogLine>& log, const std::string& name) {
  std::vector<LogLine> found;
  for (const LogLine& line : log)
    if (line.json.value("source", "") == "param" && line.json.value("name", "") == name) found.push_back(line);
  return found;
}

int frame_of_osc(const std::vector<LogLine>& log, const std::string& address) {
  for (const LogLine& line : log)
    if (line.json.value("source", "") == "osc" && line.json.value("address", "") == address) return line.frame;
  return -1;
}

void send_osc(int port, const char* path, double value) {
  lo_address to = lo_address_new("127.0.0.1", std::to_string(port).c_str());
  lo_send(to, path, "d", value);
  lo_address_free(to);
}

void send_osc(int port, const char* path, const char* text) {
  lo_address to = lo_address_new("127.0.0.1", std::to_string(port).c_str());
  lo_send(to, path, "s", text);
  lo_address_free(to);
}

class Forward : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::getenv("DISPLAY")) GTEST_SKIP() << "no X server (the suite starts Xvfb: tests/run_suite.sh)";
  }
  std::string common() const {
    return "--input synth:ball --style mosaic --frames 300 --size 160x120 --no-midi --oscquery-port -1 ";
  }
  test::TempFolder folder{"forward"};
};

// A change sent to the first instance reaches the second, which forwards
// nothing back: the same value, within a frame of the first. Both logs'
// frames are lined up by a marker sent to both at once (an unknown address,
// logged as it came and applied nowhere). In frames since the marker the
// second's frame is the first's or the next one (the forward leaves when
// the first applies the change and is applied at the second's next frame);
// one frame early is allowed for a loaded machine's jitter. A forward sent
// late (the sender left to wake on its 250 ms poll) was 2 frames behind here.
TEST_F(Forward, AChangeReachesThePeerWithinAFrame) {
  const int port_a = free_udp_port(), port_b = free_udp_port();
  const auto log_a = folder.path() / "a.jsonl", log_b = folder.path() / "b.jsonl";
  LiveInstance b(common() + "--osc-port " + std::to_string(port_b) + " --record-controls " + log_b.string(),
                 folder.path() / "b.txt");
  LiveInstance a(common() + "--osc-port " + std::to_string(port_a) + " --osc-forward 127.0.0.1:" + std::to_string(port_b) +
                     " --record-controls " + log_a.string(),
                 folder.path() / "a.txt");
  ASSERT_TRUE(wait_for_frames(log_a, 20) && wait_for_frames(log_b, 20));
  send_osc(port_a, "/cubism/marker", 1.0);
  send_osc(port_b, "/cubism/marker", 1.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  send_osc(port_a, "/cubism/mosaic/zoom/raw", 1.625);
  EXPECT_EQ(a.wait(120), 0);
  EXPECT_EQ(b.wait(120), 0);

  const auto lines_a = read_log(log_a), lines_b = read_log(log_b);
  const auto zoom_a = params_named(lines_a, "mosaic.zoom"), zoom_b = params_named(lines_b, "mosaic.zoom");
  ASSERT_EQ(zoom_a.size(), 1u);
  ASSERT_EQ(zoom_b.size(), 1u);
  EXPECT_EQ(zoom_a[0].json["value"].get<double>(), 1.625);
  EXPECT_EQ(zoom_b[0].json["value"].get<double>(), 1.625);  // raw: exactly the same value
  const int marker_a = frame_of_osc(lines_a, "/cubism/marker"), marker_b = frame_of_osc(lines_b, "/cubism/marker");
  ASSERT_GE(marker_a, 0);
  ASSERT_GE(marker_b, 0);
  const int since_a = zoom_a[0].frame - marker_a, since_b = zoom_b[0].frame - marker_b;
  std::printf("frames from the marker to the change: first %d, second %d\n", since_a, since_b);
  EXPECT_GE(since_b - since_a, -1);
  EXPECT_LE(since_b - since_a, 1);
  // The second took it as a forwarded message; nothing went back to the first.
  EXPECT_EQ(frame_of_osc(lines_a, "/cubism/mosaic/zoom/raw"), marker_a + since_a);
  EXPECT_GE(frame_of_osc(lines_b, "/cubism/mosaic/zoom/raw"), 0);
}

// Two instances that forward to each other: a change made at either shows
// once in each log (no echo, no loop), and so does a style switch; each
// message arrives once at each (an echo would come back to the sender).
TEST_F(Forward, TwoInstancesForwardingToEachOtherDoNotLoop) {
  const int port_a = free_udp_port(), port_b = free_udp_port();
  const auto log_a = folder.path() / "a.jsonl", log_b = folder.path() / "b.jsonl";
  LiveInstance a(common() + "--osc-port " + std::to_string(port_a) + " --osc-forward 127.0.0.1:" + std::to_string(port_b) +
                     " --record-controls " + log_a.string(),
                 folder.path() / "a.txt");
  LiveInstance b(common() + "--osc-port " + std::to_string(port_b) + " --osc-forward 127.0.0.1:" + std::to_string(port_a) +
                     " --record-controls " + log_b.string(),
                 folder.path() / "b.txt");
  ASSERT_TRUE(wait_for_frames(log_a, 20) && wait_for_frames(log_b, 20));
  send_osc(port_a, "/cubism/mosaic/zoom/raw", 1.625);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  send_osc(port_b, "/cubism/mosaic/rotation/raw", 0.25);
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  send_osc(port_b, "/cubism/style", "voronoi");
  EXPECT_EQ(a.wait(120), 0);
  EXPECT_EQ(b.wait(120), 0);

  for (const auto& path : {log_a, log_b}) {
    SCOPED_TRACE(path.filename().string());
    const auto lines = read_log(path);
    const auto zoom = params_named(lines, "mosaic.zoom"), rotation = params_named(lines, "mosaic.rotation");
    ASSERT_EQ(zoom.size(), 1u);
    EXPECT_EQ(zoom[0].json["value"].get<double>(), 1.625);
    ASSERT_EQ(rotation.size(), 1u);
    EXPECT_EQ(rotation[0].json["value"].get<double>(), 0.25);
    int switches = 0;
    for (const LogLine& line : lines)
      if (line.json.value("source", "") == "action" && line.json.value("action", "") == "style") {
        ++switches;
        EXPECT_EQ(line.json.value("target", ""), "voronoi");
      }
    EXPECT_EQ(switches, 1);
    // No echo either (an echo of a value already held changes nothing, so it shows only as the message that came):
    // each message came once, the original to the one it was sent to, the forward to the other.
    for (const char* address : {"/cubism/mosaic/zoom/raw", "/cubism/mosaic/rotation/raw", "/cubism/style"}) {
      int came = 0;
      for (const LogLine& line : lines)
        if (line.json.value("source", "") == "osc" && line.json.value("address", "") == address) ++came;
      EXPECT_EQ(came, 1) << address;
    }
  }
}

// A peer that is no HOST:PORT is refused with one line naming the option.
TEST(ForwardOption, ABadPeerIsRefusedWithOneLine) {
  const auto result = test::run_cubism("live --input synth:ball --frames 3 --no-midi --osc-port 0 --osc-forward nohost");
  EXPECT_NE(result.status, 0);
  EXPECT_NE(result.output.find("--osc-forward nohost: expected HOST:PORT"), std::string::npos) << result.output;
}

// An installation names its peers: [controls] peers, each HOST:PORT, checked as the config is read.
TEST(ForwardConfig, AnInstallationNamesItsPeers) {
  constexpr const char* kScene = "\n[[scene]]\ninput = \"synth:ball\"\nduration = 5\n";
  app::InstallConfig config;
  EXPECT_EQ(app::parse_install_config(std::string("[controls]\npeers = [\"127.0.0.1:9000\", \"localhost:9002\"]\n") + kScene,
                                      "site.toml", ".", config),
            "");
  EXPECT_EQ(config.peers, (std::vector<std::string>{"127.0.0.1:9000", "localhost:9002"}));
  const std::string bad = app::parse_install_config(std::string("[controls]\npeers = [\"127.0.0.1\"]\n") + kScene,
                                                    "site.toml", ".", config);
  EXPECT_NE(bad.find("site.toml:2:"), std::string::npos) << bad;
  EXPECT_NE(bad.find("controls.peers 127.0.0.1: expected HOST:PORT"), std::string::npos) << bad;
  EXPECT_NE(app::parse_install_config(std::string("[controls]\npeer = []\n") + kScene, "site.toml", ".", config), "");
}

}  // namespace
