#pragma once
// MIDI feedback to the controllers: LED rings, motor faders and pads show
// the value of the parameter a control is bound to, whatever moved it.
//
// MidiFeedback (frame loop) decides what to send: for each binding with
// `feedback = true`, the control's position that shows its parameter's
// value (the binding's range, curve and invert undone) on its own CC (14-bit:
// MSB then LSB), note (velocity; 0 is off) or pitch bend, on the binding's
// channel (any: the channel last heard from that control, else 1). It keeps
// what the control shows now: what it last sent, or what the controller last
// said (heard()), and sends only when the value that position sets differs
// from the parameter's (an integer's knob between two steps stays put). So a
// knob's own move is never echoed, and while soft takeover holds a knob that
// is not picked up (it says another value than the parameter's), the
// parameter's value is sent back at once: a motor fader returns to it, an
// LED ring or an endless encoder shows it (and the encoder then goes on from
// there, picking up at its next step).
//
// MidiOutput is the port: a named virtual output port that other programs
// connect to, plus connections to the ports `--midi-connect` names, all
// through RtMidiOut, sent from a thread of its own through a bounded queue
// (a full queue drops the message and counts it; the frame loop never waits).
#include <array>
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <span>
#include <thread>
#include <vector>

#include "controllers/bindings.hpp"
#include "controllers/midi_input.hpp"
#include "live/param_set.hpp"

class RtMidiOut;

namespace cubism::controllers {

struct MidiBytes {
  std::array<std::uint8_t, 3> bytes{};
  std::uint8_t size = 0;
};

class MidiFeedback {
 public:
  // The bindings with `feedback = true` whose parameter `params` has (allocates: at a bindings change).
  // Every one is sent at the next frame.
  void set_bindings(const Bindings& bindings, const live::ParamSet& params);
  bool empty() const { return controls_.empty(); }
  // A MIDI message from a controller (the frame loop's drained events): what its control shows now.
  void heard(std::span<const std::uint8_t> bytes);
  // Once a frame: calls emit(const MidiBytes&) for every message that makes a
  // control show its parameter's value. No allocation.
  template <typename F>
  void frame(const live::ParamSet& params, F&& emit) {
    for (Control& c : controls_) {
      const int wanted = position_of(c, params);
      if (wanted == c.shown) continue;
      // Where the control is already gives the value held (an integer or a choice between two steps): left there.
      if (c.shown >= 0 && value_at(c, c.shown, params) == params.value(c.id)) continue;
      c.shown = wanted;
      MidiBytes out[2];
      const int n = messages(c, wanted, out);
      for (int i = 0; i < n; ++i) emit(out[i]);
    }
  }

 private:
  struct Control {
    Binding binding;
    live::ParamId id = -1;
    int resolution = 127;  // 127 or 16383 (14-bit CC, pitch bend)
    int channel = 0;       // to send on
    int shown = -1;        // what the control shows, in its resolution; -1: unknown
  };
  static int position_of(const Control& c, const live::ParamSet& params);
  // The value the control at `position` sets, as the router computes it.
  static double value_at(const Control& c, int position, const live::ParamSet& params);
  static int messages(const Control& c, int position, MidiBytes (&out)[2]);
  std::vector<Control> controls_;
};

class MidiOutput {
 public:
  static constexpr std::size_t kQueue = 1024;

  MidiOutput();
  ~MidiOutput();
  MidiOutput(const MidiOutput&) = delete;
  MidiOutput& operator=(const MidiOutput&) = delete;

  // Opens the virtual output port `port_name` and connects to the ports
  // `connect` names ("all", "none", or comma-separated name fragments; never
  // the instrument's own ports, `own_prefix`...). "" or one line saying why not.
  std::string start(MidiApi api, const std::string& port_name, const std::string& own_prefix,
                    const std::string& connect);
  void stop();

  // Any thread (the frame loop): queues a message. False when the queue is full (dropped, counted).
  bool send(const MidiBytes& message);

  std::vector<std::string> connected() const;
  std::uint64_t sent() const { return sent_.load(std::memory_order_relaxed); }
  std::uint64_t dropped() const { return dropped_.load(std::memory_order_relaxed); }

 private:
  void run();
  void rescan();
  bool wanted(const std::string& name) const;

  MidiApi api_ = MidiApi::jack;
  std::string port_name_, own_prefix_, connect_;
  std::unique_ptr<RtMidiOut> virtual_port_;
  std::unique_ptr<RtMidiOut> probe_;
  struct Connection {
    std::string name;
    std::unique_ptr<RtMidiOut> out;
  };
  mutable std::mutex connections_mutex_;
  std::vector<Connection> connections_;

  std::mutex mutex_;
  std::condition_variable wake_;
  std::array<MidiBytes, kQueue> queue_{};
  std::size_t head_ = 0, count_ = 0;  // under mutex_
  bool quit_ = false;
  std::thread thread_;
  std::atomic<std::uint64_t> sent_{0}, dropped_{0};
};

}  // namespace cubism::controllers
