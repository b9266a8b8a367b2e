// The JACK side of the MIDI tests (midi_jack_test, feedback_test): the
// server they talk to, and a test's own RtMidi client opened onto a port of
// the instrument's.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>

#include <RtMidi.h>

namespace cubism::test {

// Under ctest the fixture's server is named in JACK_DEFAULT_SERVER. Run on
// its own, a test binary starts a server of its own the same way
// (tests/jack_server.sh; named after its pid, so it never meets another)
// and stops it at the end. Registered once a binary:
//   ::testing::AddGlobalTestEnvironment(new test::JackServer)
class JackServer : public ::testing::Environment {
 public:
  void SetUp() override {
    if (std::getenv("JACK_DEFAULT_SERVER")) return;
    const std::string name = "cubism-jack-" + std::to_string(::getpid());
    pidfile_ = (std::filesystem::temp_directory_path() / (name + ".pid")).string();
    ::setenv("JACK_DEFAULT_SERVER", name.c_str(), 1);
    ASSERT_EQ(std::system(("sh '" CUBISM_TEST_DATA "/jack_server.sh' start '" + pidfile_ + "'").c_str()), 0)
        << "no JACK server could be started (jackd, from the package jackd2)";
    started_ = true;
  }
  void TearDown() override {
    if (!started_) return;
    std::system(("sh '" CUBISM_TEST_DATA "/jack_server.sh' stop '" + pidfile_ + "'").c_str());
    std::filesystem::remove(pidfile_ + ".log");
  }

 private:
  std::string pidfile_;
  bool started_ = false;
};

// Opens `client`'s port (called `own_port`) onto the first port the JACK
// graph lists whose name contains `fragment`: whether it opened.
inline bool open_port_onto(RtMidi& client, const std::string& fragment, const std::string& own_port) {
  for (unsigned i = 0; i < client.getPortCount(); ++i)
    if (client.getPortName(i).find(fragment) != std::string::npos) {
      client.openPort(i, own_port);
      break;
    }
  return client.isPortOpen();
}

// The steady clock's now, as the controls stamp their events.
inline std::int64_t steady_now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace cubism::test
