// The JACK server the tests that talk to JACK share (midi_jack_test,
// feedback_test, audio_test): the ctest fixture's, or one of a binary's own.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>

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

}  // namespace cubism::test
