#include "controllers/osc_feedback.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <limits>

#ifndef CUBISM_WITH_OSC
#error "CUBISM_WITH_OSC (0 or 1) comes from CMakeLists.txt"
#endif
#if CUBISM_WITH_OSC
#include <lo/lo.h>
#endif

#include "capture/built_without.hpp"
#include "live/echo.hpp"
#include "live/log.hpp"

namespace cubism::controllers {

struct OscFeedback::Client {
  std::string host;
  int port = 0;
  void* address = nullptr;  // liblo's lo_address
  bool send_all = true;   // new (or subscribed again): every value known first
  bool failure_said = false;  // a send failed: said once for this client (a flapping one must not flood the log)
};

std::string parse_osc_target(std::string_view text, std::string& host, int& port, std::string_view option) {
  const std::string shown = std::string(option) + " " + live::shortened(text);
  const std::size_t colon = text.rfind(':');
  if (colon == std::string_view::npos || colon == 0 || colon + 1 >= text.size())
    return shown + ": expected HOST:PORT (e.g. 192.168.1.20:9000)";
  const std::string_view digits = text.substr(colon + 1);
  int number = 0;
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), number);
  if (error != std::errc() || end != digits.data() + digits.size() || !(number >= 1 && number <= 65535))
    return shown + ": the port must be 1..65535";
  const std::string name(text.substr(0, colon));
  addrinfo hints{};
  hints.ai_family = AF_INET;
  hints.ai_socktype = SOCK_DGRAM;
  addrinfo* found = nullptr;
  if (::getaddrinfo(name.c_str(), nullptr, &hints, &found) != 0 || !found)
    return shown + ": unknown host " + live::quoted(name);
  char numeric[INET_ADDRSTRLEN] = "";
  ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(found->ai_addr)->sin_addr, numeric, sizeof numeric);
  ::freeaddrinfo(found);
  host = numeric;
  port = number;
  return "";
}

std::string osc_address_of(std::string_view name) {
  std::string address = "/cubism/";
  if (name.substr(0, 2) == "b.") {
    address += "b/";
    name.remove_prefix(2);
  }
  const std::size_t dot = name.find('.');
  address += name.substr(0, dot);
  if (dot != std::string_view::npos) {
    address += '/';
    address += name.substr(dot + 1);
  }
  return address;
}

#if CUBISM_WITH_OSC
OscFeedback::OscFeedback(const live::ParamSet& params)
    : latest_(params.size(), 0.0),
      dirty_(params.size(), 0),
      known_(params.size(), std::numeric_limits<double>::quiet_NaN()) {
  addresses_.reserve(params.size());
  for (const live::ParamSpec& spec : params.specs()) addresses_.push_back(osc_address_of(spec.name));
  dirty_order_.reserve(params.size());
  taken_.reserve(params.size());
  clients_.reserve(kMaxClients);
}

OscFeedback::~OscFeedback() { stop(); }

void OscFeedback::start() {
  std::lock_guard lock(mutex_);
  if (running_) return;
  running_ = true;
  quit_ = false;
  thread_ = std::thread([this] { run(); });
}

void OscFeedback::stop() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  for (Client& client : clients_) lo_address_free(client.address);
  clients_.clear();
  std::lock_guard lock(mutex_);
  running_ = false;
}

std::string OscFeedback::subscribe(const std::string& host, int port) {
  std::lock_guard lock(mutex_);
  const bool known = std::find(members_.begin(), members_.end(), std::pair{host, port}) != members_.end();
  if (!known && members_.size() >= kMaxClients)
    return "OSC feedback: " + live::shortened(host) + ":" + std::to_string(port) + " refused: already " +
           std::to_string(kMaxClients) + " clients";
  if (!known) members_.emplace_back(host, port);
  // Known: every value again, once however often it is asked before the thread gets to it (a flood).
  const bool pending = std::any_of(requests_.begin(), requests_.end(),
                                   [&](const Request& r) { return r.join && r.host == host && r.port == port; });
  if (!pending) requests_.push_back({host, port, true});
  wake_.notify_one();
  return "";
}

bool OscFeedback::unsubscribe(const std::string& host, int port) {
  std::lock_guard lock(mutex_);
  const auto member = std::find(members_.begin(), members_.end(), std::pair{host, port});
  if (member == members_.end()) return false;
  members_.erase(member);
  requests_.push_back({host, port, false});
  wake_.notify_one();
  return true;
}

std::size_t OscFeedback::clients() const {
  std::lock_guard lock(mutex_);
  return members_.size();
}

void OscFeedback::publish(std::span<const FeedbackChange> changes) {
  if (changes.empty()) return;
  {
    std::lock_guard lock(mutex_);
    for (const FeedbackChange& change : changes) {
      if (change.id < 0 || static_cast<std::size_t>(change.id) >= latest_.size()) continue;
      const auto i = static_cast<std::size_t>(change.id);
      latest_[i] = change.unit;
      if (!dirty_[i]) {
        dirty_[i] = 1;
        dirty_order_.push_back(change.id);
      }
    }
  }
  wake_.notify_one();
}

void OscFeedback::run() {
  std::vector<Request> requests;
  std::unique_lock lock(mutex_);
  while (!quit_) {
    wake_.wait_for(lock, std::chrono::milliseconds(250),
                   [&] { return quit_ || !dirty_order_.empty() || !requests_.empty(); });
    if (quit_) break;
    requests.swap(requests_);
    lock.unlock();
    // The clients are the thread's own: made and freed here, in the order asked.
    for (const Request& request : requests) {
      const auto known = std::find_if(clients_.begin(), clients_.end(),
                                      [&](const Client& c) { return c.host == request.host && c.port == request.port; });
      if (!request.join) {
        if (known == clients_.end()) continue;
        lo_address_free(known->address);
        clients_.erase(known);
        continue;
      }
      if (known != clients_.end()) {
        known->send_all = true;
        continue;
      }
      Client& client = clients_.emplace_back();
      client.host = request.host;
      client.port = request.port;
      client.address = lo_address_new(request.host.c_str(), std::to_string(request.port).c_str());
      live::log_info("OSC feedback: sending to " + request.host + ":" + std::to_string(request.port));
    }
    requests.clear();
    lock.lock();
    taken_.clear();
    for (const live::ParamId id : dirty_order_) {
      const auto i = static_cast<std::size_t>(id);
      dirty_[i] = 0;
      taken_.push_back({id, latest_[i]});
    }
    dirty_order_.clear();
    lock.unlock();

    for (const FeedbackChange& change : taken_) known_[static_cast<std::size_t>(change.id)] = change.unit;
    auto send = [&](Client& client, std::size_t i, double unit) {
      if (!client.address) return;
      if (lo_send(client.address, addresses_[i].c_str(), "f", static_cast<float>(unit)) < 0) {
        send_errors_.fetch_add(1, std::memory_order_relaxed);
        if (!client.failure_said)
          live::log_warning("OSC feedback: " + client.host + ":" + std::to_string(client.port) + ": " +
                            live::shortened(lo_address_errstr(client.address) ? lo_address_errstr(client.address) : "send failed") +
                            " (said once; sending goes on, failures are counted)");
        client.failure_said = true;
        return;
      }
      sent_.fetch_add(1, std::memory_order_relaxed);
    };
    for (Client& client : clients_) {
      if (client.send_all) {
        client.send_all = false;
        // Every value, in spells of a few dozen: a burst of hundreds would overflow a client's socket.
        int in_spell = 0;
        for (std::size_t i = 0; i < known_.size(); ++i) {
          if (std::isnan(known_[i])) continue;
          send(client, i, known_[i]);
          if (++in_spell == 64) {
            in_spell = 0;
            std::this_thread::sleep_for(std::chrono::milliseconds(2));
          }
        }
        continue;
      }
      for (const FeedbackChange& change : taken_) send(client, static_cast<std::size_t>(change.id), change.unit);
    }
    lock.lock();
  }
}

OscForward::OscForward() {
  pending_.reserve(kQueue);
  taken_.reserve(kQueue);
}

OscForward::~OscForward() { stop(); }

std::string OscForward::add_peer(const std::string& host, int port) {
  const std::string named = host + ":" + std::to_string(port);
  if (running_) return "--osc-forward " + named + ": peers are named before the show starts";
  for (const Peer& peer : peers_)
    if (peer.host == host && peer.port == port) return "";  // named twice: sent once
  if (peers_.size() >= kMaxPeers)
    return "--osc-forward " + named + ": refused, already " + std::to_string(kMaxPeers) + " peers";
  Peer& peer = peers_.emplace_back();
  peer.host = host;
  peer.port = port;
  peer.address = lo_address_new(host.c_str(), std::to_string(port).c_str());
  return "";
}

void OscForward::start() {
  std::lock_guard lock(mutex_);
  if (running_ || peers_.empty()) return;
  running_ = true;
  quit_ = false;
  for (const Peer& peer : peers_) live::log_info("OSC forward: every control change to " + peer.host + ":" + std::to_string(peer.port));
  thread_ = std::thread([this] { run(); });
}

void OscForward::stop() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  for (Peer& peer : peers_) {
    if (peer.address) lo_address_free(peer.address);
    peer.address = nullptr;
  }
  std::lock_guard lock(mutex_);
  running_ = false;
}

void OscForward::queue(const ForwardMessage& message) {
  std::lock_guard lock(mutex_);
  if (pending_.size() >= kQueue) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  pending_.push_back(message);
}

void OscForward::send_queued() { wake_.notify_one(); }

void OscForward::run() {
  std::unique_lock lock(mutex_);
  while (!quit_) {
    wake_.wait_for(lock, std::chrono::milliseconds(250), [&] { return quit_ || !pending_.empty(); });
    if (quit_) break;
    taken_.clear();
    taken_.swap(pending_);  // both keep their capacity: no allocation in queue()
    lock.unlock();
    for (const ForwardMessage& m : taken_) {
      for (Peer& peer : peers_) {
        if (!peer.address) continue;
        int result = 0;
        switch (m.type) {
          case 'd': result = lo_send(peer.address, m.address.c_str(), "d", m.number); break;
          case 'i': result = lo_send(peer.address, m.address.c_str(), "i", static_cast<std::int32_t>(m.number)); break;
          case 's': result = lo_send(peer.address, m.address.c_str(), "s", m.text.c_str()); break;
          default: result = lo_send(peer.address, m.address.c_str(), ""); break;
        }
        if (result < 0) {
          send_errors_.fetch_add(1, std::memory_order_relaxed);
          if (!peer.failure_said)
            live::log_warning("OSC forward: " + peer.host + ":" + std::to_string(peer.port) + ": " +
                              live::shortened(lo_address_errstr(peer.address) ? lo_address_errstr(peer.address) : "send failed") +
                              " (said once; forwarding goes on, failures are counted)");
          peer.failure_said = true;
          continue;
        }
        sent_.fetch_add(1, std::memory_order_relaxed);
      }
    }
    lock.lock();
  }
}

#else
// Built without liblo (CUBISM_WITH_OSC=OFF): no thread, no client; a subscription says why.
OscFeedback::OscFeedback(const live::ParamSet&) {}
OscFeedback::~OscFeedback() = default;
void OscFeedback::start() {}
void OscFeedback::stop() {}

std::string OscFeedback::subscribe(const std::string& host, int port) {
  return "OSC feedback: " + live::shortened(host) + ":" + std::to_string(port) + ": " +
         capture::built_without("liblo", "CUBISM_WITH_OSC");
}

bool OscFeedback::unsubscribe(const std::string&, int) { return false; }
std::size_t OscFeedback::clients() const { return 0; }
void OscFeedback::publish(std::span<const FeedbackChange>) {}

OscForward::OscForward() = default;
OscForward::~OscForward() = default;
std::string OscForward::add_peer(const std::string& host, int port) {
  return "--osc-forward " + host + ":" + std::to_string(port) + ": " + capture::built_without("liblo", "CUBISM_WITH_OSC");
}
void OscForward::start() {}
void OscForward::stop() {}
void OscForward::queue(const ForwardMessage&) {}
void OscForward::send_queued() {}
#endif

}  // namespace cubism::controllers
