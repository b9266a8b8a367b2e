// The OSC handler (controllers/osc_server.*): each input is one datagram,
// handled as the socket thread handles it (a message, or a bundle of them,
// decoded with liblo), without a socket. Every datagram is counted once as
// received or malformed (a bundle: each of its messages), never fatal; what
// reaches the inbox has at most its arguments' room.
#include <cstdint>
#include <cstring>
#include <vector>

#include "controllers/control_inbox.hpp"
#include "controllers/osc_server.hpp"
#include "tests/fuzz/fuzz_support.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace cubism::controllers;
  static ControlInbox inbox(64);
  static OscServer server(inbox);
  static std::vector<DeviceEvent> events;
  // A copy in a buffer of its own, as the socket thread's: liblo reads it in place.
  std::vector<std::uint8_t> datagram(data, data + size);
  server.receive(datagram, "127.0.0.1");
  inbox.drain(events);
  for (const DeviceEvent& e : events) {
    cubism::fuzz::require(e.argument_count <= DeviceEvent::kMaxArguments, "an OSC event holds too many arguments");
  }
  return 0;
}
