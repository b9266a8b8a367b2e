#pragma once
// OSC over UDP: a socket bound to one address (127.0.0.1 unless told
// otherwise) and a thread that decodes each datagram with liblo and pushes
// its messages into the ControlInbox. Bundles are unpacked (their time tags
// are ignored: a message applies when it arrives). Malformed datagrams are
// counted, never fatal. An argument that is no usable number (NaN, infinite,
// an integer beyond 2^53) is handed on as type '?', which the router refuses
// as it refuses a blob; the first such is logged, every one counted.
//
// `/cubism/subscribe [i PORT]` and `/cubism/unsubscribe [i PORT]` are the
// server's own (they never reach the inbox): the sender's address, at PORT
// or else the port it sent from, joins or leaves the OSC feedback's clients.
#include <atomic>
#include <cstdint>
#include <span>
#include <string>
#include <thread>

#include "controllers/control_inbox.hpp"
#include "controllers/osc_feedback.hpp"

namespace cubism::controllers {

// Whether this binary has OSC (CUBISM_WITH_OSC: liblo, and libmicrohttpd for
// OSCQuery): without it start() refuses with one line, and so do
// OscFeedback::subscribe and OscQueryServer::start.
bool osc_built_in();

class OscServer {
 public:
  explicit OscServer(ControlInbox& inbox) : inbox_(inbox) {}
  ~OscServer() { stop(); }
  OscServer(const OscServer&) = delete;
  OscServer& operator=(const OscServer&) = delete;

  // Where /cubism/subscribe goes (nullptr: nowhere, such messages are counted bad). Before start().
  void set_feedback(OscFeedback* feedback) { feedback_ = feedback; }
  // Binds `address`:`port` (port 0: a free one) and starts the thread.
  // Returns "" or one line naming what is wrong (address in use, not an IPv4 address ...).
  std::string start(const std::string& address, int port);
  void stop();
  int port() const { return port_; }

  std::uint64_t received() const { return received_.load(std::memory_order_relaxed); }
  std::uint64_t malformed() const { return malformed_.load(std::memory_order_relaxed); }
  std::uint64_t bad_values() const { return bad_values_.load(std::memory_order_relaxed); }
  std::uint64_t refused_subscriptions() const { return refused_.load(std::memory_order_relaxed); }

  // What the thread does with each datagram it receives: decodes it (a
  // message or a bundle) and pushes its messages into the inbox. Callable
  // without a socket (tests, fuzzing); one caller at a time. `sender_port`:
  // the port it came from (0: unknown; a subscription must then name one).
  void receive(std::span<const std::uint8_t> datagram, const char* sender, int sender_port = 0);

 private:
  void run();
  void dispatch(const std::uint8_t* data, std::size_t size, const char* sender, int sender_port, int depth);
  // /cubism/subscribe and /cubism/unsubscribe: true if `path` is one of them (handled here).
  // `message`: liblo's lo_message (a void*; liblo's headers stay out of this interface).
  bool subscription(const char* path, void* message, const char* sender, int sender_port);
  void bad_value(const char* address, int argument, const char* what);

  ControlInbox& inbox_;
  OscFeedback* feedback_ = nullptr;
  int socket_ = -1;
  int port_ = 0;
  std::atomic<bool> running_ = false;
  std::thread thread_;
  std::atomic<std::uint64_t> received_ = 0;
  std::atomic<std::uint64_t> malformed_ = 0;
  std::atomic<std::uint64_t> bad_values_ = 0;
  std::atomic<std::uint64_t> refused_ = 0;  // subscriptions beyond OscFeedback::kMaxClients
};

}  // namespace cubism::controllers
