// Shows across machines (`live --osc-forward HOST:PORT`): two `cubism live`
// instances on loopback, each a process of its own with a window (an X
// server: the suite's Xvfb), compared through their control logs
// (--record-controls).
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <ableton/Link.hpp>
#include <lo/lo.h>
#include <nlohmann/json.hpp>

#include <cmath>

#include "app/controls.hpp"
#include "app/input_bank.hpp"
#include "app/install_config.hpp"
#include "app/installation.hpp"
#include "controllers/link_tempo.hpp"
#include "live/style.hpp"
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
    ASSERT_NE(std::getenv("DISPLAY"), nullptr) << "no X display: run the suite through `make test`, which starts Xvfb";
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

// `--cycle-styles` turns reach the peer as the styles they name at the
// first (key N's door, LiveDriver::cycle_style): the peer, started on the
// same style, is asked for each by name (a turn not ready yet is asked for
// again, by the same name).
TEST_F(Forward, CycleStylesTurnsReachThePeerByName) {
  const int port_a = free_udp_port(), port_b = free_udp_port();
  const auto log_b = folder.path() / "b.jsonl";
  LiveInstance b(common() + "--osc-port " + std::to_string(port_b) + " --record-controls " + log_b.string(),
                 folder.path() / "b.txt");
  LiveInstance a(common() + "--osc-port " + std::to_string(port_a) + " --cycle-styles 1 --osc-forward 127.0.0.1:" +
                     std::to_string(port_b),
                 folder.path() / "a.txt");
  EXPECT_EQ(a.wait(120), 0);
  EXPECT_EQ(b.wait(120), 0);
  const auto& catalog = live::style_catalog();
  std::string after_mosaic;
  for (std::size_t i = 0; i < catalog.size(); ++i)
    if (catalog[i].name == "mosaic") after_mosaic = catalog[(i + 1) % catalog.size()].name;
  std::vector<std::string> asked;
  for (const LogLine& line : read_log(log_b))
    if (line.json.value("source", "") == "osc" && line.json.value("address", "") == "/cubism/style")
      asked.push_back(line.json["args"][0].get<std::string>());
  // (Whether the peer shows it in time is the loaded machine's say: a switch waits for its style to be prepared.)
  ASSERT_FALSE(asked.empty()) << "no turn reached the peer";
  EXPECT_EQ(asked.front(), after_mosaic);
  for (const std::string& name : asked) EXPECT_FALSE(name.empty()) << "a turn went as \"the next\", not by name";
}

// What a peer heard: each message's address and its first argument, as text.
struct Heard {
  std::vector<std::string> messages;
  static int take(const char* path, const char* types, lo_arg** argv, int argc, lo_message, void* self) {
    std::string line = path;
    if (argc > 0 && (types[0] == 's' || types[0] == 'S')) line += std::string(" ") + &argv[0]->s;
    static_cast<Heard*>(self)->messages.push_back(line);
    return 0;
  }
};

// An installation with peers: each scene's turn begins with its style sent
// to them as a style switch, so a `live` peer follows the playlist's turns.
TEST(ForwardInstallation, EachTurnSendsItsStyleToThePeers) {
  lo_server peer = lo_server_new_with_proto(nullptr, LO_UDP, nullptr);
  ASSERT_NE(peer, nullptr);
  Heard heard;
  lo_server_add_method(peer, nullptr, nullptr, Heard::take, &heard);
  app::InstallOptions options;
  options.window = false;
  options.paced = false;
  options.frames = 45;
  app::InstallConfig& c = options.config;
  c.width = 160;
  c.height = 120;
  c.fps = 25.0;
  c.crossfade = 0.0;
  c.lookahead = 2;
  c.past = 4;
  c.peers = {"127.0.0.1:" + std::to_string(lo_server_get_port(peer))};
  for (const char* style : {"mosaic", "voronoi"}) {
    app::SceneConfig scene;
    scene.input = "synth:ball?size=160x120";
    scene.style = style;
    scene.duration = 0.8;  // 20 frames
    scene.name = style;
    c.scenes.push_back(scene);
  }
  const app::InstallResult result = app::run_installation(options, nullptr);
  ASSERT_EQ(result.exit_code, 0) << result.error;
  while (lo_server_recv_noblock(peer, 200) > 0) {
  }
  lo_server_free(peer);
  std::vector<std::string> styles;
  for (const std::string& m : heard.messages)
    if (m.rfind("/cubism/forwarded/style ", 0) == 0) styles.push_back(m.substr(24));
  EXPECT_EQ(styles, (std::vector<std::string>{"mosaic", "voronoi", "mosaic"}));
}

// A peer that is no HOST:PORT is refused with one line naming the option.
TEST(ForwardOption, ABadPeerIsRefusedWithOneLine) {
  const auto result = test::run_cubism("live --input synth:ball --frames 3 --no-midi --osc-port 0 --osc-forward nohost");
  EXPECT_NE(result.status, 0);
  EXPECT_NE(result.output.find("--osc-forward nohost: expected HOST:PORT"), std::string::npos) << result.output;
  // A name no resolver knows: refused before the show, in one line.
  const auto unknown = test::run_cubism(
      "live --input synth:ball --frames 3 --no-midi --osc-port 0 --osc-forward no-such-peer.invalid:9000");
  EXPECT_NE(unknown.status, 0);
  EXPECT_NE(unknown.output.find("--osc-forward no-such-peer.invalid:9000: unknown host \"no-such-peer.invalid\""),
            std::string::npos)
      << unknown.output;
  EXPECT_EQ(std::count(unknown.output.begin(), unknown.output.end(), '\n'), 1) << unknown.output;
}

// A peer that is not there (nothing listens on its port, or it went away)
// costs the show nothing: every frame is presented and nothing is said. One
// the network refuses (a subnet's broadcast address, which takes no
// datagram without SO_BROADCAST) is said once, however many sends fail.
TEST_F(Forward, APeerThatIsNotThereOrRefusedLeavesTheShowGoingWithAtMostOneLine) {
  const std::string lfo = "--lfo mosaic.zoom=sine:0.2:1 ";  // a change to forward every frame
  const std::string run = "--input synth:ball --style mosaic --frames 40 --size 160x120 --no-midi --oscquery-port -1 --osc-port 0 " +
                          lfo + "--stats " + (folder.path() / "stats.json").string() + " --osc-forward ";
  const auto gone = test::run_cubism("live " + run + "127.0.0.1:" + std::to_string(free_udp_port()));
  EXPECT_EQ(gone.status, 0) << gone.output;
  EXPECT_EQ(gone.output.find("OSC forward:"), std::string::npos) << gone.output;
  std::ifstream stats(folder.path() / "stats.json");
  EXPECT_EQ(nlohmann::json::parse(stats).value("frames_out", 0), 40);

  std::string broadcast;
  ifaddrs* interfaces = nullptr;
  if (::getifaddrs(&interfaces) == 0) {
    for (ifaddrs* i = interfaces; i && broadcast.empty(); i = i->ifa_next)
      if (i->ifa_addr && i->ifa_addr->sa_family == AF_INET && (i->ifa_flags & IFF_BROADCAST) && i->ifa_broadaddr &&
          !(i->ifa_flags & IFF_LOOPBACK)) {
        char text[INET_ADDRSTRLEN] = "";
        ::inet_ntop(AF_INET, &reinterpret_cast<sockaddr_in*>(i->ifa_broadaddr)->sin_addr, text, sizeof text);
        if (std::string(text) != "255.255.255.255" && std::string(text) != "0.0.0.0") broadcast = text;
      }
    ::freeifaddrs(interfaces);
  }
  if (broadcast.empty()) GTEST_SKIP() << "no interface with a broadcast address here";
  const auto refused = test::run_cubism("live " + run + broadcast + ":9");
  EXPECT_EQ(refused.status, 0) << refused.output;
  std::size_t said = 0;
  for (std::size_t at = refused.output.find("OSC forward: " + broadcast); at != std::string::npos;
       at = refused.output.find("OSC forward: " + broadcast, at + 1))
    ++said;
  EXPECT_EQ(said, 1u) << refused.output;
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

// One instance's controls in this process, driven as its frame loop drives
// them: before_slice each frame, its freeze (a LiveTime's) decided from the
// frame's actions, a toggle's outcome handed back (freeze_toggled), as
// LiveDriver::take_actions does.
struct Instance {
  live::ParamSet params;
  app::BankParamIds ids = app::declare_bank_params(params);
  app::Controls controls{params};
  bool frozen = false;
  int freezes_set = 0;  // frames whose actions set the freeze (not a toggle)
  double t = 0.0;
  app::FrameActions frame() {
    const std::int64_t now = std::chrono::steady_clock::now().time_since_epoch().count();
    app::FrameActions actions = controls.before_slice(t, now);
    t += 1.0;
    if (actions.freeze) frozen = *actions.freeze, ++freezes_set;
    if (actions.toggle_freeze) {
      frozen = !frozen;
      controls.freeze_toggled(frozen);
    }
    return actions;
  }
  std::string address() const { return "127.0.0.1:" + std::to_string(controls.osc()->port()); }
};

// Two instances forwarding to each other, each its OSC server on a free port.
void pair_up(Instance& a, Instance& b) {
  ASSERT_EQ(a.controls.start_osc("127.0.0.1", 0), "");
  ASSERT_EQ(b.controls.start_osc("127.0.0.1", 0), "");
  ASSERT_EQ(a.controls.add_osc_forward(b.address()), "");
  ASSERT_EQ(b.controls.add_osc_forward(a.address()), "");
}

// Frames of both (a, then b) until `done` says so, at most 10 s (a loaded machine).
template <typename Done>
bool run_until(Instance& a, Instance& b, Done done) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (std::chrono::steady_clock::now() < end) {
    const app::FrameActions fa = a.frame();
    const app::FrameActions fb = b.frame();
    if (done(fa, fb)) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return false;
}

// A freeze toggle (key F, the panel's button, a MIDI pad bound to freeze:
// each acts freeze without a value) goes to the peer as the state the frame
// loop left: a peer frozen on its own stays frozen when the first freezes,
// and both are released together; nothing comes back to the first.
TEST(ForwardFreeze, AToggleGoesAsTheStateItLeft) {
  Instance a, b;
  pair_up(a, b);
  for (int i = 0; i < 3; ++i) a.frame(), b.frame();  // the first frames prime what the peers know
  b.frozen = true;  // the peer was frozen on its own (its key F, not forwarded here)
  a.controls.act(controllers::ActionKind::freeze);  // as LiveDesk::press does for key F
  ASSERT_TRUE(run_until(a, b, [&](const app::FrameActions&, const app::FrameActions&) { return b.freezes_set > 0; }));
  EXPECT_TRUE(a.frozen);
  EXPECT_TRUE(b.frozen) << "a toggle forwarded as a toggle would have released the peer";
  a.controls.act(controllers::ActionKind::freeze);
  ASSERT_TRUE(run_until(a, b, [&](const app::FrameActions&, const app::FrameActions&) { return b.freezes_set > 1; }));
  EXPECT_FALSE(a.frozen);
  EXPECT_FALSE(b.frozen);
  for (int i = 0; i < 20; ++i) a.frame(), b.frame(), std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EXPECT_EQ(a.freezes_set, 0) << "a forwarded freeze came back";
  EXPECT_EQ(b.freezes_set, 2);
}

// Key N (and --cycle-styles, through the same door) asks for "the next
// style": the peer is asked for the style that is here, by name; a panel
// slider's value reaches the peer as it is.
TEST(ForwardKeys, TheNextStyleGoesByNameAndAPanelSliderAsItsValue) {
  Instance a, b;
  pair_up(a, b);
  a.controls.set_style("mosaic");
  b.controls.set_style("voronoi");  // the peer shows another style: "the next" would differ there
  for (int i = 0; i < 3; ++i) a.frame(), b.frame();
  const auto& catalog = live::style_catalog();
  std::string after_mosaic;
  for (std::size_t i = 0; i < catalog.size(); ++i)
    if (catalog[i].name == "mosaic") after_mosaic = catalog[(i + 1) % catalog.size()].name;
  ASSERT_FALSE(after_mosaic.empty());
  a.controls.act(controllers::ActionKind::style, -1.0, "");  // LiveDesk::press, key N
  std::string asked_at_b;
  ASSERT_TRUE(run_until(a, b, [&](const app::FrameActions&, const app::FrameActions& fb) {
    if (fb.switch_style) asked_at_b = fb.style.view();
    return fb.switch_style;
  }));
  EXPECT_EQ(asked_at_b, after_mosaic);
  a.controls.change(a.ids.input_fade, 1.25);  // LiveDesk::take_panel_requests, a slider dragged
  ASSERT_TRUE(run_until(a, b, [&](const app::FrameActions&, const app::FrameActions&) {
    return b.params.value(b.ids.input_fade) == 1.25;
  }));
}

// With Link (`live --link`) two instances share the session's tempo and
// phase, and a quantised style switch forwarded as it was asked for waits
// for the same bar at both. Two real Link sessions in this process, found
// by Link's discovery over the network's multicast (the test is skipped
// where none finds the other in 10 s).
TEST(ForwardLink, TwoLinkedInstancesShareTempoAndPhaseAndSwitchOnTheSameBar) {
  Instance a, b;
  pair_up(a, b);
  a.controls.quantize_by(a.ids.quantize);
  b.controls.quantize_by(b.ids.quantize);
  a.controls.start_link(true);
  b.controls.start_link(true);
  if (!run_until(a, b, [&](const app::FrameActions&, const app::FrameActions&) {
        return a.controls.link()->peers() > 0 && b.controls.link()->peers() > 0;
      }))
    GTEST_SKIP() << "the two Link sessions did not find each other (no multicast here?)";
  {  // 90 BPM, committed at a
    ableton::Link& link = a.controls.link()->link();
    auto state = link.captureAppSessionState();
    state.setTempo(90.0, link.clock().micros());
    link.commitAppSessionState(state);
  }
  ASSERT_TRUE(run_until(a, b, [&](const app::FrameActions&, const app::FrameActions&) {
    // (Link sends a tempo as microseconds a beat: 89.99996 arrives)
    return std::abs(b.controls.router().tempo().bpm() - 90.0) < 1e-3 && std::abs(a.controls.router().tempo().bpm() - 90.0) < 1e-3;
  })) << "b's tempo: " << b.controls.router().tempo().bpm();
  // The phase: each tempo clock's beat in the bar at one moment.
  const std::int64_t now = std::chrono::steady_clock::now().time_since_epoch().count();
  const double phase_a = std::fmod(a.controls.router().tempo().beats_at(now), 4.0);
  const double phase_b = std::fmod(b.controls.router().tempo().beats_at(now), 4.0);
  EXPECT_NEAR(std::remainder(phase_a - phase_b, 4.0), 0.0, 0.02) << phase_a << " " << phase_b;

  ASSERT_EQ(a.params.set_text("mix.quantize=bar"), "");  // forwarded too
  ASSERT_TRUE(run_until(a, b, [&](const app::FrameActions&, const app::FrameActions&) {
    return b.params.value(b.ids.quantize) == a.params.value(a.ids.quantize);
  }));
  // Asked mid-bar (the forward reaches b long before the bar).
  ASSERT_TRUE(run_until(a, b, [&](const app::FrameActions&, const app::FrameActions&) {
    const double beats = a.controls.router().tempo().beats_at(std::chrono::steady_clock::now().time_since_epoch().count());
    return std::fmod(beats, 4.0) >= 1.0 && std::fmod(beats, 4.0) < 2.0;
  }));
  const auto steady = [] { return std::chrono::steady_clock::now().time_since_epoch().count(); };
  const double asked_at = a.controls.router().tempo().beats_at(steady());
  a.controls.act(controllers::ActionKind::style, -1.0, "voronoi");
  std::int64_t went_a = -1, went_b = -1;
  ASSERT_TRUE(run_until(a, b, [&](const app::FrameActions& fa, const app::FrameActions& fb) {
    if (fa.switch_style && went_a < 0) went_a = steady();
    if (fb.switch_style && went_b < 0) went_b = steady();
    return went_a >= 0 && went_b >= 0;
  }));
  // Both on the bar after the one it was asked in, counted in a's beats.
  const controllers::Tempo& tempo = a.controls.router().tempo();
  const double bar_asked = std::floor(asked_at / 4.0);
  std::printf("asked at beat %.3f; went ahead at a's beat %.3f (a), %.3f (b)\n", asked_at, tempo.beats_at(went_a),
              tempo.beats_at(went_b));
  EXPECT_EQ(std::floor(tempo.beats_at(went_a) / 4.0), bar_asked + 1);
  EXPECT_EQ(std::floor(tempo.beats_at(went_b) / 4.0), bar_asked + 1);
}

}  // namespace
