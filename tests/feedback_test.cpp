// Feedback to controllers end to end (docs/guide.md, "Feedback"): an OSC
// client on loopback (a liblo server here) subscribes and receives the
// values a MIDI control, sent through a real JACK server into the
// instrument's input port, moved; a JACK MIDI client on the feedback output
// receives a `feedback = true` binding's CC (soft takeover shown, no echo of
// the knob's own move); OSCQuery answers GET / with the tree and ?HOST_INFO.
// The JACK server is the ctest fixture's, or this binary's own when run alone
// (tests/jack_server.sh), as in midi_jack_test. Waits are on conditions,
// with generous deadlines.
#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <RtMidi.h>
#include <lo/lo.h>
#include <nlohmann/json.hpp>

#include "app/controls.hpp"
#include "controllers/bindings.hpp"
#include "controllers/midi_output.hpp"
#include "jack_client.hpp"
#include "live/style.hpp"
#include "test_support.hpp"

namespace cubism {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

std::int64_t now_ns() { return test::steady_now_ns(); }

[[maybe_unused]] ::testing::Environment* const jack_server = ::testing::AddGlobalTestEnvironment(new test::JackServer);

// An OSC client as TouchOSC would be: a liblo server on a free loopback port, keeping the last value of each address.
class OscClient {
 public:
  OscClient() {
    server_ = lo_server_new_with_proto(nullptr, LO_UDP, [](int, const char*, const char*) {});
    lo_server_add_method(server_, nullptr, "f", &OscClient::on_message, this);
  }
  ~OscClient() { lo_server_free(server_); }
  int port() const { return lo_server_get_port(server_); }
  void poll() {
    while (lo_server_recv_noblock(server_, 0) > 0) {
    }
  }
  std::optional<float> last(const std::string& address) const {
    const auto found = values_.find(address);
    if (found == values_.end()) return std::nullopt;
    return found->second;
  }
  std::size_t messages() const { return messages_; }

 private:
  static int on_message(const char* path, const char*, lo_arg** argv, int, lo_message, void* self) {
    auto* client = static_cast<OscClient*>(self);
    client->values_[path] = argv[0]->f;
    ++client->messages_;
    return 0;
  }
  lo_server server_ = nullptr;
  std::map<std::string, float> values_;
  std::size_t messages_ = 0;
};

// A controller's MIDI in: a JACK client connected to the instrument's feedback output.
class MidiListener {
 public:
  explicit MidiListener(const std::string& port) {
    in_ = std::make_unique<RtMidiIn>(RtMidi::UNIX_JACK, "cubism-test-listener");
    in_->setCallback(&MidiListener::on_message, this);
    test::open_port_onto(*in_, port, "in");
  }
  bool open() const { return in_->isPortOpen(); }
  std::vector<std::vector<unsigned char>> received() const {
    std::lock_guard lock(mutex_);
    return received_;
  }
  // The last value received on CC `number`, or -1.
  int last_cc(int number) const {
    std::lock_guard lock(mutex_);
    for (auto m = received_.rbegin(); m != received_.rend(); ++m)
      if (m->size() == 3 && ((*m)[0] & 0xF0) == 0xB0 && (*m)[1] == number) return (*m)[2];
    return -1;
  }

 private:
  static void on_message(double, std::vector<unsigned char>* bytes, void* self) {
    auto* listener = static_cast<MidiListener*>(self);
    std::lock_guard lock(listener->mutex_);
    listener->received_.push_back(*bytes);
  }
  std::unique_ptr<RtMidiIn> in_;
  mutable std::mutex mutex_;
  std::vector<std::vector<unsigned char>> received_;
};

struct Feedback : ::testing::Test {
  void SetUp() override {
    style->declare(params);
    controls = std::make_unique<app::Controls>(params);
    ASSERT_EQ(controls->start_osc("127.0.0.1", 0), "");
  }
  void TearDown() override {
    sender.reset();
    if (controls) controls->finish();
  }
  // MIDI through JACK: the instrument's ports and a sender into its input.
  void start_midi() {
    ASSERT_EQ(controls->start_midi("jack", port, "none"), "") << "the fixture's JACK server should be running";
    ASSERT_NE(controls->midi_output(), nullptr) << "the feedback output port opens with the input";
    sender = std::make_unique<RtMidiOut>(RtMidi::UNIX_JACK, "cubism-test-sender");
    ASSERT_TRUE(test::open_port_onto(*sender, port + ":", "out"))
        << "the virtual port " << port << " is not visible to other JACK clients";
    // The connection takes effect a moment later (longer on a busy machine): an unbound CC until one arrives.
    ASSERT_TRUE(frames_until([&] {
      send({0xB0, 119, 0});
      return controls->router().counters().midi > 0;
    })) << "nothing sent into the input port arrived";
  }
  void bind(const std::string& toml) {
    controllers::Bindings bindings;
    ASSERT_EQ(controllers::parse_bindings(toml, "test.toml", bindings), "");
    ASSERT_EQ(controls->set_bindings(bindings), "");
  }
  void send(std::initializer_list<unsigned char> bytes) {
    std::vector<unsigned char> message(bytes);
    sender->sendMessage(&message);
  }
  // Runs frames (before_slice) until `done` holds or 10 s pass; the OSC client reads what came between.
  template <typename F>
  bool frames_until(F&& done) {
    const auto deadline = Clock::now() + 10s;
    while (Clock::now() < deadline) {
      controls->before_slice(t, now_ns());
      t += 1.0;
      client.poll();
      if (done()) return true;
      std::this_thread::sleep_for(5ms);
    }
    return false;
  }
  // As frames_until, doing act(attempt) first and again every 300 ms: JACK on a busy machine (the
  // dummy backend's xruns) loses a cycle's MIDI now and then, so each step is asked for again.
  template <typename A, typename F>
  bool retrying(A&& act, F&& done) {
    const auto deadline = Clock::now() + 10s;
    for (int attempt = 0; Clock::now() < deadline; ++attempt) {
      act(attempt);
      for (const auto next = Clock::now() + 300ms; Clock::now() < next;) {
        controls->before_slice(t, now_ns());
        t += 1.0;
        client.poll();
        if (done()) return true;
        std::this_thread::sleep_for(5ms);
      }
    }
    return false;
  }
  // The panel moves `param` to `unit` (again after a detour, if what it sent was lost).
  void panel_to(live::ParamId param, double unit, int attempt) {
    if (attempt > 0) {
      controls->change(param, params.from_unit(param, unit < 0.5 ? 0.9 : 0.1));
      controls->before_slice(t, now_ns());
      t += 1.0;
    }
    controls->change(param, params.from_unit(param, unit));
  }
  live::ParamId id(const char* name) const { return *params.find(name); }

  const std::string port = "cubism-fb-test";
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  std::unique_ptr<app::Controls> controls;
  std::unique_ptr<RtMidiOut> sender;
  OscClient client;
  double t = 0.0;
};

TEST_F(Feedback, AnOscClientThatSubscribedReceivesTheValuesAMidiControlMoved) {
  start_midi();
  bind("[[binding]]\nmidi = \"cc\"\nnumber = 20\nparam = \"mosaic.rotation\"\npickup = false\n");
  // /cubism/subscribe with the port to send to (the test's socket sends from another).
  lo_address instrument = lo_address_new("127.0.0.1", std::to_string(controls->osc()->port()).c_str());
  ASSERT_GT(lo_send(instrument, "/cubism/subscribe", "i", client.port()), 0);
  lo_address_free(instrument);
  ASSERT_TRUE(frames_until([&] { return controls->osc_feedback()->clients() == 1; })) << "the subscription arrived";
  // A new client is sent every value first: the zoom, untouched, among them (in 0..1 of its range).
  const live::ParamId zoom = id("mosaic.zoom"), rotation = id("mosaic.rotation");
  ASSERT_TRUE(frames_until([&] { return client.last("/cubism/mosaic/zoom").has_value(); }));
  EXPECT_NEAR(*client.last("/cubism/mosaic/zoom"), params.to_unit(zoom, params.value(zoom)), 1e-6);
  EXPECT_GE(client.messages(), params.size()) << "every parameter's value, one message each";

  ASSERT_TRUE(retrying([&](int) { send({0xB0, 20, 127}); }, [&] { return client.last("/cubism/mosaic/rotation") == 1.0f; }))
      << "rotation is " << params.value(rotation) << " here, "
      << client.last("/cubism/mosaic/rotation").value_or(-1.0f) << " at the client";
  ASSERT_TRUE(retrying([&](int) { send({0xB0, 20, 0}); }, [&] { return client.last("/cubism/mosaic/rotation") == 0.0f; }));
  // Unsubscribed: no more.
  lo_address again = lo_address_new("127.0.0.1", std::to_string(controls->osc()->port()).c_str());
  lo_send(again, "/cubism/unsubscribe", "i", client.port());
  lo_address_free(again);
  ASSERT_TRUE(frames_until([&] { return controls->osc_feedback()->clients() == 0; }));
  EXPECT_EQ(controls->router().counters().bad, 0u) << "subscriptions are the OSC server's own, never bad addresses";
}

TEST_F(Feedback, AnOscFeedbackTargetReceivesEveryChangeWhateverMadeIt) {
  ASSERT_EQ(controls->add_osc_feedback("127.0.0.1:" + std::to_string(client.port())), "");
  const live::ParamId zoom = id("mosaic.zoom");
  ASSERT_TRUE(frames_until([&] { return client.last("/cubism/mosaic/zoom").has_value(); }));
  controls->change(zoom, params.from_unit(zoom, 0.25));  // the panel
  ASSERT_TRUE(frames_until([&] { return client.last("/cubism/mosaic/zoom") && std::abs(*client.last("/cubism/mosaic/zoom") - 0.25f) < 1e-6; }));
  // An LFO moves it every frame: the client follows.
  ASSERT_EQ(controls->add_lfo("mosaic.zoom=square:0.2:1"), "");
  const std::size_t before = client.messages();
  ASSERT_TRUE(frames_until([&] { return client.messages() > before; }));

  std::string host;
  int target_port = 0;
  EXPECT_NE(controllers::parse_osc_target("127.0.0.1", host, target_port), "");
  EXPECT_NE(controllers::parse_osc_target("127.0.0.1:0", host, target_port), "");
  EXPECT_NE(controllers::parse_osc_target("127.0.0.1:9x", host, target_port), "");
  EXPECT_NE(controllers::parse_osc_target("no-such-host.invalid:9000", host, target_port), "");
  EXPECT_EQ(controllers::parse_osc_target("localhost:9000", host, target_port), "");
  EXPECT_EQ(host, "127.0.0.1");
  EXPECT_EQ(target_port, 9000);
}

TEST_F(Feedback, AJackMidiClientReceivesTheCcOfAFeedbackBinding) {
  start_midi();
  MidiListener listener(port + "-out:");
  ASSERT_TRUE(listener.open()) << "the feedback output " << port << "-out is not visible to other JACK clients";
  const std::string binding = "[[binding]]\nmidi = \"cc\"\nnumber = 21\nparam = \"mosaic.zoom\"\nfeedback = true\n";
  bind(binding);
  const live::ParamId zoom = id("mosaic.zoom");
  // The connection takes effect a moment later (longer on a busy machine): the value moves until one arrives.
  int step = 0;
  ASSERT_TRUE(frames_until([&] {
    controls->change(zoom, params.from_unit(zoom, ++step % 2 ? 0.25 : 0.5));
    return !listener.received().empty();
  })) << "nothing sent from the feedback port arrived";
  ASSERT_TRUE(retrying([&](int attempt) { panel_to(zoom, 0.75, attempt); }, [&] { return listener.last_cc(21) == 95; }))
      << "the value is sent (0.75 of 127)";
  // New bindings (a reload) send every value again, the one held now.
  const std::size_t before_reload = listener.received().size();
  ASSERT_TRUE(retrying([&](int) { bind(binding); },
                       [&] { return listener.received().size() > before_reload && listener.last_cc(21) == 95; }));
  ASSERT_TRUE(retrying([&](int attempt) { panel_to(zoom, 1.0, attempt); }, [&] { return listener.last_cc(21) == 127; }));
  // Soft takeover: the knob, far from the value, does not take it over and is sent the value back.
  const std::size_t before = listener.received().size();
  ASSERT_TRUE(retrying([&](int) { send({0xB0, 21, 10}); },
                       [&] { return listener.received().size() > before && listener.last_cc(21) == 127; }))
      << "the knob not picked up is shown the parameter's value";
  EXPECT_EQ(params.to_unit(zoom, params.value(zoom)), 1.0);
  // At the value it picks up; its own moves are not echoed.
  ASSERT_TRUE(retrying(
      [&](int) {
        send({0xB0, 21, 127});
        send({0xB0, 21, 64});
      },
      [&] { return params.value(zoom) == params.from_unit(zoom, 64.0 / 127.0); }));
  for (int i = 0; i < 20; ++i) frames_until([] { return true; });  // what was sent again arrives
  const std::size_t settled = listener.received().size();
  for (int i = 0; i < 40; ++i) frames_until([] { return true; });
  EXPECT_EQ(listener.received().size(), settled) << "the knob's own move came back";
  ASSERT_TRUE(retrying([&](int attempt) { panel_to(zoom, 0.0, attempt); }, [&] { return listener.last_cc(21) == 0; }));
}

// With --midi-connect all, neither port connects to the other (the input would hear its own feedback), nor to
// the instrument's probes; a controller's ports (here the test's own) are connected both ways.
TEST(FeedbackPorts, TheInputAndTheFeedbackOutputNeverConnectToEachOther) {
  const std::string name = "cubism-loop-test";
  RtMidiOut controller_out(RtMidi::UNIX_JACK, "loop-controller");
  controller_out.openVirtualPort("knobs");
  RtMidiIn controller_in(RtMidi::UNIX_JACK, "loop-controller-leds");
  controller_in.openVirtualPort("leds");
  controllers::MidiOutput output;
  ASSERT_EQ(output.start(controllers::MidiApi::jack, name + "-out", name, "all"), "");
  controllers::ControlInbox inbox(64);
  controllers::MidiInput input(inbox);
  ASSERT_EQ(input.start(controllers::MidiApi::jack, name, "all"), "");
  const auto own = [&](const std::vector<std::string>& ports) {
    for (const std::string& port : ports)
      if (port.rfind(name, 0) == 0) return port;
    return std::string();
  };
  const auto has = [](const std::vector<std::string>& ports, const char* fragment) {
    return std::any_of(ports.begin(), ports.end(), [&](const std::string& p) { return p.find(fragment) != std::string::npos; });
  };
  const auto deadline = Clock::now() + 10s;  // the output connects at start and at each rescan (1 s)
  while (Clock::now() < deadline && !(has(input.connected(), "knobs") && has(output.connected(), "leds")))
    std::this_thread::sleep_for(50ms);
  EXPECT_TRUE(has(input.connected(), "knobs"));
  EXPECT_TRUE(has(output.connected(), "leds"));
  EXPECT_EQ(own(input.connected()), "") << "the input connected to the instrument's own port";
  EXPECT_EQ(own(output.connected()), "") << "the feedback output connected to the instrument's own port";
  input.stop();
  output.stop();
}

// A plain HTTP/1.0 GET on loopback: the status and the body.
std::pair<int, std::string> http_get(int port, const std::string& target) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  timeval timeout{10, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
  sockaddr_in where{};
  where.sin_family = AF_INET;
  where.sin_port = htons(static_cast<std::uint16_t>(port));
  where.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&where), sizeof where) != 0) {
    ::close(fd);
    return {-1, ""};
  }
  const std::string request = "GET " + target + " HTTP/1.0\r\nHost: 127.0.0.1\r\n\r\n";
  if (::send(fd, request.data(), request.size(), 0) != static_cast<ssize_t>(request.size())) {
    ::close(fd);
    return {-1, ""};
  }
  std::string response;
  char buffer[4096];
  for (ssize_t n; (n = ::recv(fd, buffer, sizeof buffer, 0)) > 0;) response.append(buffer, static_cast<std::size_t>(n));
  ::close(fd);
  const std::size_t space = response.find(' ');
  const std::size_t body = response.find("\r\n\r\n");
  if (space == std::string::npos || body == std::string::npos) return {-1, response};
  return {std::atoi(response.c_str() + space + 1), response.substr(body + 4)};
}

TEST_F(Feedback, OscQueryAnswersWithTheTreeItsRangesAndValues) {
  ASSERT_EQ(controls->start_oscquery(0), "");
  const int http = controls->oscquery()->port();
  ASSERT_GT(http, 0);
  const live::ParamId zoom = id("mosaic.zoom");
  controls->change(zoom, params.from_unit(zoom, 0.75));
  controls->before_slice(t, now_ns());  // the frame boundary publishes the values

  const auto [status, body] = http_get(http, "/");
  ASSERT_EQ(status, 200) << body;
  const nlohmann::json tree = nlohmann::json::parse(body);
  EXPECT_EQ(tree["FULL_PATH"], "/");
  const nlohmann::json& node = tree["CONTENTS"]["cubism"]["CONTENTS"]["mosaic"]["CONTENTS"]["zoom"];
  EXPECT_EQ(node["FULL_PATH"], "/cubism/mosaic/zoom");
  EXPECT_EQ(node["TYPE"], "f");
  EXPECT_EQ(node["ACCESS"], 3);
  EXPECT_EQ(node["RANGE"][0]["MIN"], 0.0);
  EXPECT_EQ(node["RANGE"][0]["MAX"], 1.0);
  EXPECT_NEAR(node["VALUE"][0].get<double>(), 0.75, 1e-9);
  EXPECT_FALSE(node["DESCRIPTION"].get<std::string>().empty());
  const nlohmann::json& raw = node["CONTENTS"]["raw"];
  EXPECT_EQ(raw["RANGE"][0]["MIN"].get<double>(), params.spec(zoom).min);
  EXPECT_EQ(raw["RANGE"][0]["MAX"].get<double>(), params.spec(zoom).max);
  EXPECT_EQ(raw["VALUE"][0].get<double>(), params.value(zoom));

  // A change shows at the next frame boundary; one node and one attribute can be asked for.
  controls->change(zoom, params.from_unit(zoom, 0.5));
  controls->before_slice(t + 1, now_ns());
  const auto [value_status, value] = http_get(http, "/cubism/mosaic/zoom?VALUE");
  ASSERT_EQ(value_status, 200) << value;
  EXPECT_NEAR(nlohmann::json::parse(value)["VALUE"][0].get<double>(), 0.5, 1e-9);

  const auto [info_status, info] = http_get(http, "/?HOST_INFO");
  ASSERT_EQ(info_status, 200) << info;
  const nlohmann::json host = nlohmann::json::parse(info);
  EXPECT_EQ(host["OSC_PORT"], controls->osc()->port());
  EXPECT_EQ(host["OSC_TRANSPORT"], "UDP");
  EXPECT_EQ(host["OSC_IP"], "127.0.0.1");
  EXPECT_TRUE(host["EXTENSIONS"]["RANGE"].get<bool>());

  EXPECT_EQ(http_get(http, "/cubism/no/such").first, 404);
}

// /cubism/subscribe as the OSC server reads it (no socket): the sender's port, or the one named; never the inbox's.
TEST(FeedbackSubscriptions, ThePortIsTheSendersOrTheOneNamedAndTheClientsAreBounded) {
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  style->declare(params);
  controllers::ControlInbox inbox(64);
  controllers::OscFeedback feedback(params);  // not started: the requests wait
  controllers::OscServer server(inbox);
  server.set_feedback(&feedback);
  auto datagram = [](lo_message message, const char* path) {
    std::vector<std::uint8_t> bytes(lo_message_length(message, path));
    std::size_t size = bytes.size();
    lo_message_serialise(message, path, bytes.data(), &size);
    lo_message_free(message);
    return bytes;
  };
  lo_message bare = lo_message_new();
  server.receive(datagram(bare, "/cubism/subscribe"), "127.0.0.1", 0);
  EXPECT_EQ(feedback.clients(), 0u) << "no port known: refused";
  lo_message bad_port = lo_message_new();
  lo_message_add_int32(bad_port, 70000);
  server.receive(datagram(bad_port, "/cubism/subscribe"), "127.0.0.1", 5000);
  EXPECT_EQ(feedback.clients(), 0u) << "a port beyond 65535 is refused";
  EXPECT_EQ(server.bad_values(), 1u);
  lo_message own = lo_message_new();
  server.receive(datagram(own, "/cubism/subscribe"), "127.0.0.1", 5000);
  EXPECT_EQ(feedback.clients(), 1u) << "the port it sent from";
  for (int port = 6000; port < 6100; ++port) {  // a flood: at most kMaxClients
    lo_message named = lo_message_new();
    lo_message_add_int32(named, port);
    server.receive(datagram(named, "/cubism/subscribe"), "127.0.0.1", 5000);
  }
  EXPECT_EQ(feedback.clients(), controllers::OscFeedback::kMaxClients);
  EXPECT_EQ(server.refused_subscriptions(), 100u - (controllers::OscFeedback::kMaxClients - 1));  // said once
  lo_message leave = lo_message_new();
  server.receive(datagram(leave, "/cubism/unsubscribe"), "127.0.0.1", 5000);
  EXPECT_EQ(feedback.clients(), controllers::OscFeedback::kMaxClients - 1);
  std::vector<controllers::DeviceEvent> events;
  inbox.drain(events);
  EXPECT_TRUE(events.empty()) << "subscriptions are the server's own";
}

TEST(FeedbackOptions, AMalformedTargetOrPortIsBadInputInOneLine) {
  const test::CommandResult target =
      test::run_cubism("live --input synth:ball --frames 3 --no-midi --osc-port 0 --osc-feedback nohost");
  EXPECT_EQ(target.status, 2) << target.output;
  EXPECT_NE(target.output.find("--osc-feedback nohost: expected HOST:PORT"), std::string::npos) << target.output;
  const test::CommandResult port =
      test::run_cubism("live --input synth:ball --frames 3 --no-midi --osc-port 0 --oscquery-port 70000");
  EXPECT_EQ(port.status, 2) << port.output;
  EXPECT_NE(port.output.find("--oscquery-port 70000: must be 0..65535"), std::string::npos) << port.output;
}

TEST(FeedbackBindings, TheFeedbackKeyReadsBackAndIsForParameterControlsOnly) {
  controllers::Bindings bindings;
  ASSERT_EQ(controllers::parse_bindings("[[binding]]\nmidi = \"cc\"\nnumber = 7\nparam = \"mosaic.zoom\"\nfeedback = true\n",
                                        "b.toml", bindings),
            "");
  ASSERT_EQ(bindings.list.size(), 1u);
  EXPECT_TRUE(bindings.list[0].feedback);
  controllers::Bindings again;
  ASSERT_EQ(controllers::parse_bindings(controllers::format_bindings(bindings), "again.toml", again), "");
  EXPECT_TRUE(again.list[0].feedback);
  EXPECT_NE(controllers::parse_bindings("[[binding]]\nmidi = \"note\"\nnumber = 36\naction = \"tap\"\nfeedback = true\n",
                                        "b.toml", bindings),
            "");
  EXPECT_NE(controllers::parse_bindings("[[binding]]\nmidi = \"program\"\nparam = \"mosaic.zoom\"\nfeedback = true\n",
                                        "b.toml", bindings),
            "");
  EXPECT_NE(controllers::parse_bindings("[[binding]]\nmidi = \"cc\"\nnumber = 7\nparam = \"mosaic.zoom\"\nfeedback = 1\n",
                                        "b.toml", bindings),
            "");
}

TEST(FeedbackBindings, UnshapeUndoesShape) {
  controllers::Binding b;
  for (const auto curve : {controllers::ControlCurve::linear, controllers::ControlCurve::exponential,
                           controllers::ControlCurve::logarithmic})
    for (const bool invert : {false, true}) {
      b.curve = curve;
      b.invert = invert;
      b.range_low = 0.2;
      b.range_high = 0.8;
      for (double p = 0.0; p <= 1.0; p += 0.125) EXPECT_NEAR(b.unshape(b.shape(p)), p, 1e-9);
    }
  EXPECT_EQ(b.unshape(std::nan("")), b.invert ? 1.0 : 0.0);
}

// The decisions, without a port: notes light pads, 14-bit CCs and pitch bend send both halves.
TEST(FeedbackBindings, NotesFourteenBitCcsAndPitchBend) {
  live::ParamSet params;
  std::unique_ptr<live::Style> style = live::find_style("mosaic")->make(1);
  style->declare(params);
  controllers::Bindings bindings;
  ASSERT_EQ(controllers::parse_bindings(
                "[[binding]]\nmidi = \"note\"\nchannel = 2\nnumber = 36\nparam = \"mosaic.zoom\"\nfeedback = true\n"
                "[[binding]]\nmidi = \"cc\"\nnumber = 1\nbits = 14\nparam = \"mosaic.rotation\"\nfeedback = true\n"
                "[[binding]]\nmidi = \"pitch_bend\"\nparam = \"mosaic.offset_x\"\nfeedback = true\n"
                "[[binding]]\nmidi = \"cc\"\nnumber = 2\nparam = \"mosaic.offset_y\"\n",
                "b.toml", bindings),
            "");
  controllers::MidiFeedback feedback;
  feedback.set_bindings(bindings, params);
  const live::ParamId zoom = *params.find("mosaic.zoom"), rotation = *params.find("mosaic.rotation");
  params.set(zoom, params.spec(zoom).max);
  params.set(rotation, params.spec(rotation).max);
  std::vector<controllers::MidiBytes> sent;
  feedback.frame(params, [&](const controllers::MidiBytes& m) { sent.push_back(m); });
  ASSERT_EQ(sent.size(), 4u) << "a note, an MSB and an LSB, a pitch bend; none for the binding without feedback";
  EXPECT_EQ(sent[0].bytes[0], 0x91);
  EXPECT_EQ(sent[0].bytes[1], 36);
  EXPECT_EQ(sent[0].bytes[2], 127);
  EXPECT_EQ(sent[1].bytes[0], 0xB0);
  EXPECT_EQ(sent[1].bytes[1], 1);
  EXPECT_EQ(sent[1].bytes[2], 127);
  EXPECT_EQ(sent[2].bytes[1], 33);
  EXPECT_EQ(sent[2].bytes[2], 127);
  EXPECT_EQ(sent[3].bytes[0], 0xE0);
  sent.clear();
  feedback.frame(params, [&](const controllers::MidiBytes& m) { sent.push_back(m); });
  EXPECT_TRUE(sent.empty()) << "nothing changed, nothing sent";
  // The controller says what the pad shows: the same value is not sent again, another is corrected.
  const std::uint8_t off[] = {0x81, 36, 0};
  feedback.heard(off);
  feedback.frame(params, [&](const controllers::MidiBytes& m) { sent.push_back(m); });
  ASSERT_EQ(sent.size(), 1u);
  EXPECT_EQ(sent[0].bytes[2], 127);
}

}  // namespace
}  // namespace cubism
