#include "controllers/midi_output.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <RtMidi.h>

#include "controllers/midi_ports.hpp"

namespace cubism::controllers {

namespace {

using midi_ports::ignore_error;
using midi_ports::to_rtmidi;

}  // namespace

// ---- MidiFeedback

void MidiFeedback::set_bindings(const Bindings& bindings, const live::ParamSet& params) {
  // What a control was heard showing stays known across a reload: keyed by its message.
  std::vector<Control> made;
  for (const Binding& b : bindings.list) {
    if (!b.feedback || b.device != DeviceKind::midi || b.param.empty()) continue;
    const std::optional<live::ParamId> id = params.find(b.param);
    if (!id) continue;
    Control& c = made.emplace_back();
    c.binding = b;
    c.id = *id;
    c.resolution = (b.midi == MidiType::pitch_bend || (b.midi == MidiType::control_change && b.bits == 14)) ? 16383 : 127;
    c.channel = b.channel >= 0 ? b.channel : 0;
  }
  controls_ = std::move(made);
}

void MidiFeedback::heard(std::span<const std::uint8_t> bytes) {
  if (bytes.size() < 2 || controls_.empty()) return;
  const int status = bytes[0] & 0xF0, channel = bytes[0] & 0x0F;
  const int first = bytes[1] & 0x7F, second = bytes.size() >= 3 ? bytes[2] & 0x7F : 0;
  if (bytes.size() < 3 && status != 0xC0 && status != 0xD0) return;
  for (Control& c : controls_) {
    const Binding& b = c.binding;
    if (b.channel >= 0 && b.channel != channel) continue;
    int shown = -1;
    if (b.midi == MidiType::control_change && status == 0xB0) {
      if (first == b.number) shown = b.bits == 14 ? (second << 7) | (c.shown >= 0 ? c.shown & 0x7F : 0) : second;
      else if (b.bits == 14 && first == b.number + 32) shown = ((c.shown >= 0 ? c.shown : 0) & ~0x7F) | second;
    } else if (b.midi == MidiType::note_on && (status == 0x90 || status == 0x80) && first == b.number) {
      shown = status == 0x80 ? 0 : second;
    } else if (b.midi == MidiType::pitch_bend && status == 0xE0) {
      shown = (second << 7) | first;
    }
    if (shown < 0) continue;
    c.shown = shown;
    c.channel = channel;
  }
}

int MidiFeedback::position_of(const Control& c, const live::ParamSet& params) {
  const double unit = params.to_control(c.id, params.value(c.id));
  const double position = c.binding.unshape(std::isfinite(unit) ? unit : 0.0);
  return static_cast<int>(std::lround(position * c.resolution));
}

double MidiFeedback::value_at(const Control& c, int position, const live::ParamSet& params) {
  return params.from_control(c.id, c.binding.shape(static_cast<double>(position) / c.resolution));
}

int MidiFeedback::messages(const Control& c, int position, MidiBytes (&out)[2]) {
  const auto channel = static_cast<std::uint8_t>(c.channel & 0x0F);
  const auto seven = [](int v) { return static_cast<std::uint8_t>(v & 0x7F); };
  const Binding& b = c.binding;
  switch (b.midi) {
    case MidiType::control_change:
      if (b.bits == 14) {
        out[0] = {{static_cast<std::uint8_t>(0xB0 | channel), seven(b.number), seven(position >> 7)}, 3};
        out[1] = {{static_cast<std::uint8_t>(0xB0 | channel), seven(b.number + 32), seven(position)}, 3};
        return 2;
      }
      out[0] = {{static_cast<std::uint8_t>(0xB0 | channel), seven(b.number), seven(position)}, 3};
      return 1;
    case MidiType::note_on:  // velocity 0: the pad's light off
      out[0] = {{static_cast<std::uint8_t>(0x90 | channel), seven(b.number), seven(position)}, 3};
      return 1;
    case MidiType::pitch_bend:
      out[0] = {{static_cast<std::uint8_t>(0xE0 | channel), seven(position), seven(position >> 7)}, 3};
      return 1;
    default: return 0;
  }
}

// ---- MidiOutput

MidiOutput::MidiOutput() = default;

MidiOutput::~MidiOutput() { stop(); }

std::string MidiOutput::start(MidiApi api, const std::string& port_name, const std::string& own_prefix,
                              const std::string& connect) {
  stop();
  api_ = api;
  port_name_ = port_name;
  own_prefix_ = own_prefix;
  connect_ = connect;
  try {
    auto port = std::make_unique<RtMidiOut>(to_rtmidi(api), port_name);
    port->setErrorCallback(ignore_error, nullptr);
    port->openVirtualPort(port_name);
    probe_ = std::make_unique<RtMidiOut>(to_rtmidi(api), port_name + "-probe");
    probe_->setErrorCallback(ignore_error, nullptr);
    virtual_port_ = std::move(port);
  } catch (const RtMidiError& e) {
    probe_.reset();
    return std::string("MIDI feedback (") + (api == MidiApi::jack ? "JACK" : "ALSA") + "): " + e.getMessage();
  }
  {
    std::lock_guard lock(mutex_);
    quit_ = false;
    head_ = count_ = 0;
  }
  rescan();
  thread_ = std::thread([this] { run(); });
  return "";
}

void MidiOutput::stop() {
  {
    std::lock_guard lock(mutex_);
    quit_ = true;
  }
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
  std::lock_guard lock(connections_mutex_);
  connections_.clear();
  virtual_port_.reset();
  probe_.reset();
}

bool MidiOutput::send(const MidiBytes& message) {
  {
    std::lock_guard lock(mutex_);
    if (count_ == kQueue) {
      dropped_.fetch_add(1, std::memory_order_relaxed);
      return false;
    }
    queue_[(head_ + count_) % kQueue] = message;
    ++count_;
  }
  wake_.notify_one();
  return true;
}

void MidiOutput::run() {
  auto next_scan = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  std::unique_lock lock(mutex_);
  while (!quit_) {
    wake_.wait_until(lock, next_scan, [this] { return quit_ || count_ > 0; });
    if (quit_) break;
    while (count_ > 0) {
      const MidiBytes message = queue_[head_];
      head_ = (head_ + 1) % kQueue;
      --count_;
      lock.unlock();
      {
        std::lock_guard connections(connections_mutex_);
        try {
          virtual_port_->sendMessage(message.bytes.data(), message.size);
          for (Connection& c : connections_) c.out->sendMessage(message.bytes.data(), message.size);
          sent_.fetch_add(1, std::memory_order_relaxed);
        } catch (const RtMidiError&) {
          dropped_.fetch_add(1, std::memory_order_relaxed);  // a port gone: the next scan closes it
        }
      }
      lock.lock();
    }
    if (std::chrono::steady_clock::now() >= next_scan) {
      lock.unlock();
      rescan();
      next_scan = std::chrono::steady_clock::now() + std::chrono::seconds(1);
      lock.lock();
    }
  }
}

bool MidiOutput::wanted(const std::string& name) const {
  // Never the instrument's own ports (its input would hear its own feedback), nor the probes.
  if (name.rfind(own_prefix_ + ":", 0) == 0 || name.rfind(own_prefix_ + "-", 0) == 0 || name.rfind(port_name_, 0) == 0)
    return false;
  return midi_ports::listed(connect_, name);
}

void MidiOutput::rescan() {
  if (!probe_ || connect_ == "none") return;
  midi_ports::rescan(
      *probe_, connections_mutex_, connections_, [](const Connection& c) -> const std::string& { return c.name; },
      [this](const std::string& name) { return wanted(name); },
      [this](unsigned index, const std::string& name) {
        Connection c{name, std::make_unique<RtMidiOut>(to_rtmidi(api_), port_name_ + "-to")};
        c.out->setErrorCallback(ignore_error, nullptr);
        c.out->openPort(index, port_name_ + "-to");
        if (c.out->isPortOpen()) connections_.push_back(std::move(c));
      });
}

std::vector<std::string> MidiOutput::connected() const {
  std::lock_guard lock(connections_mutex_);
  std::vector<std::string> names;
  for (const Connection& c : connections_) names.push_back(c.name);
  return names;
}

}  // namespace cubism::controllers
