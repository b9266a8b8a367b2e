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

#include "live/param_set.hpp"

namespace cubism::controllers {

// "HOST:PORT" (an IPv4 address or a host name, port 1..65535) into the host's
// numeric IPv4 address and the port. "" or one line naming what is wrong.
std::string parse_osc_target(std::string_view text, std::string& host, int& port);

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

}  // namespace cubism::controllers
