#include "controllers/midi_input.hpp"

#include <chrono>
#include <algorithm>
#include <iostream>
#include <sstream>

#include <RtMidi.h>
#include <alsa/asoundlib.h>
#ifndef CUBISM_WITH_JACK
#error "CUBISM_WITH_JACK (0 or 1) comes from CMakeLists.txt"
#endif
#if CUBISM_WITH_JACK
#include <jack/jack.h>
#endif

#include "capture/built_without.hpp"

#include "controllers/midi_ports.hpp"

namespace cubism::controllers {

struct MidiInput::Connection {
  MidiInput* owner = nullptr;
  std::string name;  // the port as the system names it; the virtual port: its own name
  bool is_virtual = false;  // set before the port opens: the callback never reads virtual_port_ (assigned after)
  std::unique_ptr<RtMidiIn> in;
};

namespace {

using midi_ports::ignore_error;
using midi_ports::to_rtmidi;

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Opening the virtual port: an error the callback reports is kept (user: a std::string).
void keep_error(RtMidiError::Type type, const std::string& message, void* user) {
  if (type == RtMidiError::WARNING || type == RtMidiError::DEBUG_WARNING) return;
  auto* kept = static_cast<std::string*>(user);
  if (kept->empty()) *kept = message;
}

#if CUBISM_WITH_JACK
// libjack prints to stderr when no server runs; the one line start() returns says it instead.
void quiet_jack(const char*) {}
#endif

// libasound prints its own failures (no /dev/snd/seq) to stderr; start() says it in one line.
void quiet_alsa(const char*, int, const char*, int, const char*, ...) {}

// libjack's and libasound's own messages go nowhere; what failed is said once by the caller.
void quiet_library_messages(MidiApi api) {
  if (api == MidiApi::jack) {
#if CUBISM_WITH_JACK
    jack_set_error_function(quiet_jack);
    jack_set_info_function(quiet_jack);
#endif
  } else {
    snd_lib_error_set_handler(quiet_alsa);
  }
}

// RtMidi's constructors print warnings to std::cerr before any callback can be
// set; while one of these lives, std::cerr goes into `text` instead.
class CerrCapture {
 public:
  CerrCapture() : previous_(std::cerr.rdbuf(buffer_.rdbuf())) {}
  ~CerrCapture() { std::cerr.rdbuf(previous_); }
  CerrCapture(const CerrCapture&) = delete;
  CerrCapture& operator=(const CerrCapture&) = delete;
  // The first non-empty line written, without RtMidi's blank lines around it.
  std::string first_line() const {
    std::istringstream lines(buffer_.str());
    std::string line;
    while (std::getline(lines, line))
      if (!line.empty()) return line;
    return "";
  }

 private:
  std::stringstream buffer_;
  std::streambuf* previous_;
};

// Built without JACK (CUBISM_WITH_JACK=OFF), its API is refused here, before
// RtMidi (whose own JACK backend the distribution may still link) is asked.
std::string jack_left_out(MidiApi api) {
  if (api != MidiApi::jack || CUBISM_WITH_JACK) return "";
  return capture::built_without("JACK", "CUBISM_WITH_JACK");
}

}  // namespace

void MidiInput::on_message(double, std::vector<unsigned char>* bytes, void* user) {
  auto* connection = static_cast<Connection*>(user);
  if (!bytes || bytes->empty()) return;
  DeviceEvent event;
  event.kind = DeviceKind::midi;
  event.arrival_ns = steady_ns();
  event.device.assign(connection->owner->port_name_);
  if (!connection->is_virtual) event.device.assign(connection->name);
  event.truncated = bytes->size() > DeviceEvent::kMaxBytes;
  for (std::size_t i = 0; i < bytes->size() && i < DeviceEvent::kMaxBytes; ++i) event.bytes[event.byte_count++] = (*bytes)[i];
  connection->owner->received_.fetch_add(1, std::memory_order_relaxed);
  connection->owner->inbox_.push(event);
}

std::string MidiInput::start(MidiApi api, const std::string& port_name, const std::string& connect) {
  stop();
  api_ = api;
  port_name_ = port_name;
  connect_ = connect;
  const char* api_name = api == MidiApi::jack ? "JACK" : "ALSA";
  if (std::string left_out = jack_left_out(api); !left_out.empty()) return std::string("MIDI (") + api_name + "): " + left_out;
  quiet_library_messages(api);
  const std::string hint = api == MidiApi::jack ? " (is a JACK server running?)" : " (is there an ALSA sequencer, /dev/snd/seq?)";
  std::string failure;
  try {
    CerrCapture quiet;
    auto port = std::make_unique<Connection>();
    port->owner = this;
    port->name = port_name;
    port->is_virtual = true;
    port->in = std::make_unique<RtMidiIn>(to_rtmidi(api), port_name, 4096);
    // RtMidi warns (and goes on, unusable) when the client cannot be made.
    failure = quiet.first_line();
    if (failure.empty()) {
      port->in->setErrorCallback(keep_error, &failure);
      port->in->ignoreTypes(true, false, true);  // keep clock (timing), drop sysex and active sensing
      port->in->setCallback(on_message, port.get());
      // Fails through the callback, or throws (RtMidi's isPortOpen() is false for virtual ports).
      port->in->openVirtualPort(port_name);
      port->in->setErrorCallback(ignore_error, nullptr);
    }
    if (failure.empty()) {
      virtual_port_ = std::move(port);
      probe_ = std::make_unique<RtMidiIn>(to_rtmidi(api), port_name + "-probe");
      probe_->setErrorCallback(ignore_error, nullptr);
    }
  } catch (const RtMidiError& e) {
    failure = e.getMessage();
  }
  if (!failure.empty()) {
    virtual_port_.reset();
    probe_.reset();
    return std::string("MIDI (") + api_name + "): " + failure + hint;
  }
  running_ = true;
  rescan();
  watcher_ = std::thread([this] { watch(); });
  return "";
}

std::string list_midi_ports(MidiApi api, std::vector<std::string>& out) {
  out.clear();
  if (std::string left_out = jack_left_out(api); !left_out.empty()) return left_out;
  quiet_library_messages(api);
  try {
    CerrCapture quiet;
    RtMidiIn probe(to_rtmidi(api), "cubism-devices");
    if (std::string failure = quiet.first_line(); !failure.empty()) return failure;
    probe.setErrorCallback(ignore_error, nullptr);
    const unsigned count = probe.getPortCount();
    for (unsigned i = 0; i < count; ++i) out.push_back(probe.getPortName(i));
  } catch (const RtMidiError& e) {
    return e.getMessage();
  }
  return "";
}

MidiInput::MidiInput(ControlInbox& inbox) : inbox_(inbox) {}

MidiInput::~MidiInput() { stop(); }

void MidiInput::stop() {
  {
    std::lock_guard lock(wake_mutex_);
    running_ = false;
  }
  wake_.notify_all();
  if (watcher_.joinable()) watcher_.join();
  std::lock_guard lock(mutex_);
  connections_.clear();
  virtual_port_.reset();
  probe_.reset();
}

bool MidiInput::wanted(const std::string& name) const {
  // Never our own ports (the virtual port, the probe, the feedback output "NAME-out" show up in the list).
  if (name.find(port_name_ + ":") == 0 || name.find(port_name_ + "-") == 0 || name.find(port_name_ + "-probe") != std::string::npos) return false;
  return midi_ports::listed(connect_, name);
}

void MidiInput::rescan() {
  if (!probe_) return;
  midi_ports::rescan(
      *probe_, mutex_, connections_, [](const std::unique_ptr<Connection>& c) -> const std::string& { return c->name; },
      [this](const std::string& name) { return wanted(name); },
      [this](unsigned index, const std::string& name) {
        auto c = std::make_unique<Connection>();
        c->owner = this;
        c->name = name;
        c->in = std::make_unique<RtMidiIn>(to_rtmidi(api_), port_name_ + "-in", 4096);
        c->in->setErrorCallback(ignore_error, nullptr);
        c->in->ignoreTypes(true, false, true);
        c->in->setCallback(on_message, c.get());
        c->in->openPort(index, port_name_ + "-in");
        if (c->in->isPortOpen()) connections_.push_back(std::move(c));
      });
}

void MidiInput::watch() {
  std::unique_lock lock(wake_mutex_);
  while (running_) {
    wake_.wait_for(lock, std::chrono::seconds(1), [this] { return !running_; });
    if (!running_) break;
    lock.unlock();
    rescan();
    lock.lock();
  }
}

std::vector<std::string> MidiInput::connected() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> names;
  for (const auto& c : connections_) names.push_back(c->name);
  return names;
}

}  // namespace cubism::controllers
