// What the MIDI input and the MIDI output share about the system's ports:
// the API, the connect list, and the scan that keeps a connection to every
// port the list names (controllers/midi_input.cpp, midi_output.cpp). Private
// to those two: it includes RtMidi.
#pragma once

#include <algorithm>
#include <mutex>
#include <sstream>
#include <string>
#include <vector>

#include <RtMidi.h>

#include "controllers/midi_input.hpp"

namespace cubism::controllers::midi_ports {

inline RtMidi::Api to_rtmidi(MidiApi api) { return api == MidiApi::jack ? RtMidi::UNIX_JACK : RtMidi::LINUX_ALSA; }

// RtMidi reports some errors through a callback instead of throwing; kept
// quiet, the calls' results say what matters.
inline void ignore_error(RtMidiError::Type, const std::string&, void*) {}

// Whether a connect list names `port`: "all", or fragments of port names
// separated by commas ("none" or "": no port). The caller leaves its own ports out first.
inline bool listed(const std::string& connect, const std::string& port) {
  if (connect == "none" || connect.empty()) return false;
  if (connect == "all") return true;
  std::stringstream list(connect);
  std::string fragment;
  while (std::getline(list, fragment, ','))
    if (!fragment.empty() && port.find(fragment) != std::string::npos) return true;
  return false;
}

// One scan of the ports `probe` lists: under `mutex`, the connections to
// ports no longer listed are dropped (reopened when they come back), and
// `open(index, name)` is called for each listed port that `wanted` names
// and no connection has (name_of(connection): its port's name); it adds the
// connection if the port opened. A port gone between the listing and the
// opening (RtMidiError) is the next scan's to retry; a listing that fails
// changes nothing.
template <typename Connection, typename NameOf, typename Wanted, typename Open>
void rescan(RtMidi& probe, std::mutex& mutex, std::vector<Connection>& connections, NameOf name_of, Wanted wanted,
            Open open) {
  std::vector<std::string> present;
  try {
    const unsigned count = probe.getPortCount();
    for (unsigned i = 0; i < count; ++i) present.push_back(probe.getPortName(i));
  } catch (const RtMidiError&) {
    return;
  }
  std::lock_guard lock(mutex);
  std::erase_if(connections, [&](const Connection& c) {
    return std::find(present.begin(), present.end(), name_of(c)) == present.end();
  });
  for (unsigned i = 0; i < present.size(); ++i) {
    const std::string& name = present[i];
    if (!wanted(name)) continue;
    if (std::any_of(connections.begin(), connections.end(), [&](const Connection& c) { return name_of(c) == name; }))
      continue;
    try {
      open(i, name);
    } catch (const RtMidiError&) {
      // The port went away between listing and opening: the next scan retries.
    }
  }
}

}  // namespace cubism::controllers::midi_ports
