#pragma once
// OSC feedback: the parameters' values, sent to the OSC clients that asked
// (`/cubism/subscribe`, `--osc-feedback HOST:PORT`), so a TouchOSC or Open
// Stage Control layout shows what the instrument holds whatever moved it.
// Each value goes as one message (not bundled), `/cubism/[b/]<style>/<param> f`
// with the value in 0..1 of its range, the form the OSC server reads.
//
// The frame loop hands over the parameters that changed in a frame
// (publish(): a copy into slots made at construction, under a lock, no
// allocation); a thread of its own sends them through liblo (which allocates
// as it sends). A parameter changed again before the thread sent it is sent
// once, with its last value. A new client is sent every value first.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "controllers/device_event.hpp"
#include "live/param_set.hpp"

namespace cubism::controllers {

// "HOST:PORT" (an IPv4 address or a host name, port 1..65535) into the host's
// numeric IPv4 address and the port. "" or one line naming what is wrong,
// starting with `option` (the flag or key that gave it).
std::string parse_osc_target(std::string_view text, std::string& host, int& port,
                             std::string_view option = "--osc-feedback");

// A parameter's OSC address: "b.mosaic.zoom" -> "/cubism/b/mosaic/zoom".
std::string osc_address_of(std::string_view name);

struct FeedbackChange {
  live::ParamId id = -1;
  double unit = 0.0;  // the value in 0..1 of its range
};

class OscFeedback {
 public:
  static constexpr std::size_t kMaxClients = 16;

  // Reads the parameters' names (their addresses); the values come through publish().
  explicit OscFeedback(const live::ParamSet& params);
  ~OscFeedback();
  OscFeedback(const OscFeedback&) = delete;
  OscFeedback& operator=(const OscFeedback&) = delete;

  void start();  // the sender thread
  void stop();

  // Any thread: sends to HOST (numeric IPv4) : PORT from now on, every value
  // first. A client already there is sent every value again. "" or why not
  // (kMaxClients already).
  std::string subscribe(const std::string& host, int port);
  // Any thread: sends no more to HOST:PORT. False if it was not a client.
  bool unsubscribe(const std::string& host, int port);

  // Frame loop, once a frame: the parameters that changed since the last call.
  void publish(std::span<const FeedbackChange> changes);

  std::size_t clients() const;
  std::uint64_t sent() const { return sent_.load(std::memory_order_relaxed); }
  std::uint64_t send_errors() const { return send_errors_.load(std::memory_order_relaxed); }

 private:
  struct Client;
  void run();

  std::vector<std::string> addresses_;  // by ParamId
  std::thread thread_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  // Under mutex_: the latest unit value of each parameter changed and not yet
  // taken by the thread, in the order first changed; the clients' requests.
  std::vector<double> latest_;
  std::vector<char> dirty_;
  std::vector<live::ParamId> dirty_order_;
  struct Request {
    std::string host;
    int port = 0;
    bool join = true;
  };
  std::vector<Request> requests_;                   // in the order asked
  std::vector<std::pair<std::string, int>> members_;  // the clients once the requests are carried out
  bool quit_ = false;
  bool running_ = false;
  // The thread's own.
  std::vector<double> known_;  // every value taken so far (NaN: none yet), for a new client
  std::vector<FeedbackChange> taken_;
  std::vector<Client> clients_;
  std::atomic<std::uint64_t> sent_{0}, send_errors_{0};
};

// Forwarding (`live --osc-forward HOST:PORT`, an installation's [controls]
// peers): every control change this instance applies goes to the peers as
// the OSC message that makes the same change there, tagged as forwarded by
// the address prefix "/cubism/forwarded/" in place of "/cubism/"
// (/cubism/forwarded/mosaic/zoom/raw d 1.25, /cubism/forwarded/style s
// voronoi). The OSC server takes such a message as its untagged form and
// marks the event's device "forwarded:SENDER" (kForwardedDevice); what a
// forwarded event changes is never forwarded again, so two instances that
// forward to each other do not loop (app/controls.cpp decides what goes).
inline constexpr std::string_view kForwardedPrefix = "/cubism/forwarded/";
inline constexpr std::string_view kForwardedDevice = "forwarded:";
inline bool is_forwarded(const DeviceEvent& event) {
  return event.kind == DeviceKind::osc && event.device.view().substr(0, kForwardedDevice.size()) == kForwardedDevice;
}

// One message to forward: its address (with the forwarded prefix) and one argument.
struct ForwardMessage {
  FixedString<128> address;
  char type = 'd';  // 'd' a double, 'i' an int32, 's' a string, 'N' no argument
  double number = 0.0;
  FixedString<64> text;
};

// The sender: the frame loop queues the frame's messages (queue(): a copy
// into slots made at construction, under a lock, no allocation; beyond
// kQueue a frame's messages are dropped and counted), and a thread of its
// own sends each, in order, to every peer through liblo as soon as it is
// woken (send_queued(), once a frame), so a peer has them within its next frame.
class OscForward {
 public:
  static constexpr std::size_t kMaxPeers = 16;
  static constexpr std::size_t kQueue = 4096;

  OscForward();
  ~OscForward();
  OscForward(const OscForward&) = delete;
  OscForward& operator=(const OscForward&) = delete;

  // Before start(): one more peer (numeric IPv4 and port). "" or why not.
  std::string add_peer(const std::string& host, int port);
  std::size_t peers() const { return peers_.size(); }
  void start();
  void stop();

  // Frame loop.
  void queue(const ForwardMessage& message);
  void send_queued();

  std::uint64_t sent() const { return sent_.load(std::memory_order_relaxed); }
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }
  std::uint64_t send_errors() const { return send_errors_.load(std::memory_order_relaxed); }

 private:
  struct Peer {
    std::string host;
    int port = 0;
    void* address = nullptr;  // liblo's lo_address
    bool failure_said = false;
  };
  void run();

  std::vector<Peer> peers_;  // fixed once started
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable wake_;
  // Under mutex_: the messages queued and not yet taken; the thread swaps them for its own (emptied) slots.
  std::vector<ForwardMessage> pending_, taken_;
  bool quit_ = false;
  bool running_ = false;
  std::atomic<std::uint64_t> sent_{0}, dropped_{0}, send_errors_{0};
};

}  // namespace cubism::controllers
