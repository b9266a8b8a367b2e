#include "controllers/osc_server.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cmath>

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

bool osc_built_in() { return CUBISM_WITH_OSC; }

#if CUBISM_WITH_OSC
namespace {

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

constexpr std::int64_t kLargestExactInteger = std::int64_t{1} << 53;

template <typename T>
T read_unaligned(const void* at) {
  T value;
  std::memcpy(&value, at, sizeof value);
  return value;
}

std::uint32_t read_be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

}  // namespace

std::string OscServer::start(const std::string& address, int port) {
  stop();
  sockaddr_in where{};
  where.sin_family = AF_INET;
  where.sin_port = htons(static_cast<std::uint16_t>(port));
  if (port < 0 || port > 65535) return "--osc-port " + std::to_string(port) + ": must be 0 .. 65535";
  if (inet_pton(AF_INET, address.c_str(), &where.sin_addr) != 1)
    return "--osc-bind " + address + ": not an IPv4 address";
  socket_ = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (socket_ < 0) return std::string("OSC: socket: ") + std::strerror(errno);
  if (::bind(socket_, reinterpret_cast<sockaddr*>(&where), sizeof where) != 0) {
    const std::string error = "OSC: cannot listen on " + address + ":" + std::to_string(port) + ": " + std::strerror(errno);
    ::close(socket_);
    socket_ = -1;
    return error;
  }
  socklen_t length = sizeof where;
  ::getsockname(socket_, reinterpret_cast<sockaddr*>(&where), &length);
  port_ = ntohs(where.sin_port);
  running_ = true;
  thread_ = std::thread([this] { run(); });
  return "";
}

void OscServer::stop() {
  running_ = false;
  if (thread_.joinable()) thread_.join();
  if (socket_ >= 0) ::close(socket_);
  socket_ = -1;
}

void OscServer::run() {
  std::array<std::uint8_t, 65536> datagram{};
  while (running_.load(std::memory_order_relaxed)) {
    pollfd p{socket_, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    sockaddr_in from{};
    socklen_t length = sizeof from;
    const ssize_t size = ::recvfrom(socket_, datagram.data(), datagram.size(), 0, reinterpret_cast<sockaddr*>(&from), &length);
    if (size <= 0) continue;
    char sender[INET_ADDRSTRLEN + 8] = "";
    inet_ntop(AF_INET, &from.sin_addr, sender, sizeof sender);
    dispatch(datagram.data(), static_cast<std::size_t>(size), sender, ntohs(from.sin_port), 0);
  }
}

void OscServer::receive(std::span<const std::uint8_t> datagram, const char* sender, int sender_port) {
  dispatch(datagram.data(), datagram.size(), sender, sender_port, 0);
}

bool OscServer::subscription(const char* path, void* message, const char* sender, int sender_port) {
  const bool join = std::strcmp(path, "/cubism/subscribe") == 0;
  if (!join && std::strcmp(path, "/cubism/unsubscribe") != 0) return false;
  int port = sender_port;
  if (lo_message_get_argc(message) >= 1) {
    const char type = lo_message_get_types(message)[0];
    const void* value = lo_message_get_argv(message)[0];
    double number = -1.0;
    if (type == LO_INT32) number = read_unaligned<std::int32_t>(value);
    else if (type == LO_FLOAT) number = read_unaligned<float>(value);
    else if (type == LO_DOUBLE) number = read_unaligned<double>(value);
    else if (type == LO_INT64) number = static_cast<double>(read_unaligned<std::int64_t>(value));
    if (!(number >= 1.0 && number <= 65535.0) || number != std::floor(number)) {
      bad_value(path, 0, "no port (1..65535)");
      return true;
    }
    port = static_cast<int>(number);
  }
  if (!feedback_ || !(port >= 1 && port <= 65535)) {
    malformed_.fetch_add(1, std::memory_order_relaxed);
    return true;
  }
  if (join) {
    // Said once, counted always: a flood of subscriptions must not flood the log.
    if (std::string refused = feedback_->subscribe(sender, port); !refused.empty())
      if (refused_.fetch_add(1, std::memory_order_relaxed) == 0)
        live::log_warning(refused + " (more refusals are counted, not said again)");
  } else if (feedback_->unsubscribe(sender, port)) {
    live::log_info(std::string("OSC feedback: ") + sender + ":" + std::to_string(port) + " unsubscribed");
  }
  return true;
}

void OscServer::bad_value(const char* address, int argument, const char* what) {
  // Said once, counted always: a flood of bad values must not flood the log.
  if (bad_values_.fetch_add(1, std::memory_order_relaxed) == 0)
    live::log_warning("OSC: " + live::shortened(address) + ": argument " + std::to_string(argument + 1) + " is " + what +
                      " (refused; such arguments are counted, not said again)");
}

void OscServer::dispatch(const std::uint8_t* data, std::size_t size, const char* sender, int sender_port, int depth) {
  // A bundle: "#bundle\0", an 8-byte time tag, then elements of (int32 size, content).
  if (size >= 16 && std::memcmp(data, "#bundle", 8) == 0) {
    if (depth > 8) {
      malformed_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    std::size_t at = 16;
    while (at + 4 <= size) {
      const std::uint32_t element = read_be32(data + at);
      at += 4;
      if (element > size - at || element % 4 != 0) {
        malformed_.fetch_add(1, std::memory_order_relaxed);
        return;
      }
      dispatch(data + at, element, sender, sender_port, depth + 1);
      at += element;
    }
    return;
  }
  int result = 0;
  // liblo takes the bytes as void* but only reads them (the message is a copy).
  void* bytes = const_cast<std::uint8_t*>(data);
  lo_message message = lo_message_deserialise(bytes, size, &result);
  if (!message) {
    malformed_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  received_.fetch_add(1, std::memory_order_relaxed);
  if (const char* path = lo_get_path(bytes, static_cast<ssize_t>(size)); path && subscription(path, message, sender, sender_port)) {
    lo_message_free(message);
    return;
  }
  DeviceEvent event;
  event.kind = DeviceKind::osc;
  event.arrival_ns = steady_ns();
  event.device.assign(sender);
  const char* path = lo_get_path(bytes, static_cast<ssize_t>(size));
  if (!path || !event.address.assign(path)) event.truncated = true;
  // Another instance's forward (OscForward): the message as it is meant,
  // marked as forwarded so that what it changes is not forwarded again.
  if (path && std::strncmp(path, kForwardedPrefix.data(), kForwardedPrefix.size()) == 0) {
    char untagged[160] = "/cubism/";
    std::strncat(untagged, path + kForwardedPrefix.size(), sizeof untagged - std::strlen(untagged) - 1);
    if (!event.address.assign(untagged)) event.truncated = true;
    char device[64];
    std::snprintf(device, sizeof device, "%.*s%s", static_cast<int>(kForwardedDevice.size()), kForwardedDevice.data(), sender);
    event.device.assign(device);
  }
  const int count = lo_message_get_argc(message);
  const char* types = lo_message_get_types(message);
  lo_arg** argv = lo_message_get_argv(message);
  if (count > static_cast<int>(DeviceEvent::kMaxArguments)) event.truncated = true;
  for (int i = 0; i < count && i < static_cast<int>(DeviceEvent::kMaxArguments); ++i) {
    OscArgument& a = event.arguments[event.argument_count++];
    a.type = types[i];
    // liblo's argument pointers point into the message at 4-byte steps: an
    // 8-byte value may sit misaligned, so every value is copied out by bytes.
    const void* value = argv[i];
    switch (types[i]) {
      case LO_FLOAT: a.number = read_unaligned<float>(value); break;
      case LO_DOUBLE: a.number = read_unaligned<double>(value); break;
      case LO_INT32: a.number = read_unaligned<std::int32_t>(value); break;
      case LO_INT64: {
        const std::int64_t h = read_unaligned<std::int64_t>(value);
        // Beyond 2^53 a double no longer holds every integer: no parameter goes there.
        if (h > kLargestExactInteger || h < -kLargestExactInteger) {
          bad_value(path ? path : "?", i, "an integer beyond 2^53");
          a.type = '?';
        }
        a.number = a.type == '?' ? 0.0 : static_cast<double>(h);
        break;
      }
      case LO_TRUE: a.number = 1; break;
      case LO_FALSE: a.number = 0; break;
      case LO_STRING:
      case LO_SYMBOL:
        a.type = 's';
        if (!a.text.assign(static_cast<const char*>(value))) event.truncated = true;
        break;
      default: a.type = '?'; a.number = 0; break;  // blobs, MIDI, ...: the router rejects them by type
    }
    if ((a.type == LO_FLOAT || a.type == LO_DOUBLE) && !std::isfinite(a.number)) {
      bad_value(path ? path : "?", i, std::isnan(a.number) ? "NaN" : "infinite");
      a.type = '?';  // the router refuses it as it refuses a blob; the log writes null
      a.number = 0;
    }
  }
  lo_message_free(message);
  inbox_.push(event);
}

#else
// Built without liblo (CUBISM_WITH_OSC=OFF): no socket is opened, nothing is decoded.
std::string OscServer::start(const std::string&, int port) {
  return "--osc-port " + std::to_string(port) + ": " + capture::built_without("liblo", "CUBISM_WITH_OSC");
}

void OscServer::stop() {}

void OscServer::receive(std::span<const std::uint8_t>, const char*, int) {
  malformed_.fetch_add(1, std::memory_order_relaxed);
}
#endif

}  // namespace cubism::controllers
