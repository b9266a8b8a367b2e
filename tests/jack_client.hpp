// The JACK side of the MIDI tests (midi_jack_test, feedback_test): the
// server they talk to (jack_server.hpp), and a test's own RtMidi client
// opened onto a port of the instrument's.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>

#include <RtMidi.h>

#include "jack_server.hpp"

namespace cubism::test {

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
