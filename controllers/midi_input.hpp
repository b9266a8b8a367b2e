#pragma once
// MIDI in through RtMidi: a named virtual input port that other programs
// connect to, plus connections to hardware ports chosen by name (or all of
// them). A watcher thread reconnects ports that vanish and come back. Every
// message goes into the ControlInbox from RtMidi's callback thread; nothing
// here blocks it.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "controllers/control_inbox.hpp"

class RtMidiIn;

namespace cubism::controllers {

enum class MidiApi { jack, alsa };

// The MIDI input ports other programs offer through `api` (for `cubism devices`).
// "" and `out`, or one line saying why the API is unavailable.
std::string list_midi_ports(MidiApi api, std::vector<std::string>& out);

class MidiInput {
 public:
  explicit MidiInput(ControlInbox& inbox);
  ~MidiInput();
  MidiInput(const MidiInput&) = delete;
  MidiInput& operator=(const MidiInput&) = delete;

  // Opens the virtual port `port_name` and connects to the ports `connect`
  // names: "all", "none", or comma-separated name fragments. Returns "" or
  // one line saying why MIDI is unavailable (no JACK server, no ALSA sequencer).
  std::string start(MidiApi api, const std::string& port_name, const std::string& connect);
  void stop();

  // Names of the hardware ports currently connected.
  std::vector<std::string> connected() const;
  std::uint64_t received() const { return received_.load(std::memory_order_relaxed); }

 private:
  struct Connection;
  static void on_message(double delta, std::vector<unsigned char>* bytes, void* user);
  void watch();
  void rescan();
  bool wanted(const std::string& name) const;

  ControlInbox& inbox_;
  MidiApi api_ = MidiApi::jack;
  std::string port_name_;
  std::string connect_;
  std::unique_ptr<Connection> virtual_port_;
  std::unique_ptr<RtMidiIn> probe_;
  mutable std::mutex mutex_;
  std::vector<std::unique_ptr<Connection>> connections_;
  std::atomic<std::uint64_t> received_ = 0;
  std::atomic<bool> running_ = false;
  std::mutex wake_mutex_;
  std::condition_variable wake_;
  std::thread watcher_;
};

}  // namespace cubism::controllers
