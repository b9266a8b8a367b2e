#pragma once
// Ableton Link (`live --link`): the tempo clock (tempo.hpp) follows a Link
// session's tempo and phase, and a tap or a MIDI clock changes the session's
// tempo. Owned and called by the frame-loop thread only; Link's own threads
// (discovery, measurement) run inside the ableton::Link object.
//
// The frame loop reads the session through captureAppSessionState, not the
// audio variant: that one may be called from one realtime audio thread only,
// and the frame loop is not one (an audio thread of its own may come to use
// it). The app variant takes a lock briefly and copies a few numbers; it
// allocates nothing. A commit (only when a tap or a MIDI clock changed the
// tempo) hands the state to Link's thread, which may allocate.
//
// Beats: the tempo clock's beat count is the session's beatAtTime(t, 4), the
// quantum 4 being a bar. Its phase in the bar (beats mod 4) is the session's,
// shared with every peer, so mix.quantize's beat (the next whole beat) and
// bar (the next multiple of 4) fall on the session's beats and bars, and an
// LFO of division 4 starts its cycle on the session's downbeat. The count's
// magnitude is this peer's own and may jump by less than a bar when it joins
// a session.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>

#include "controllers/tempo.hpp"

namespace ableton {
class Link;
}

namespace cubism::controllers {

class LinkTempo {
 public:
  static constexpr double kQuantum = 4.0;  // beats a bar: the phase the session shares

  // A Link session at `bpm`. `discovery`: enabled, joining the peers on the
  // network; false: a session of one that never touches the network (tests).
  LinkTempo(double bpm, bool discovery);
  ~LinkTempo();
  LinkTempo(const LinkTempo&) = delete;
  LinkTempo& operator=(const LinkTempo&) = delete;

  // Once a frame, at the frame's steady-clock time: a tempo a tap or a MIDI
  // clock measured since the last call becomes the session's (from now on),
  // a tap lands the session's beat on it where this peer is alone in the
  // session (with peers the phase is theirs, and stays), and then `tempo`
  // follows the session: its tempo and its beat count at now_ns.
  void update(Tempo& tempo, std::int64_t now_ns);
  // The same with the Link clock's time of now_ns given (tests step time exactly).
  void update(Tempo& tempo, std::int64_t now_ns, std::chrono::microseconds link_now);

  bool discovery() const { return discovery_; }
  std::size_t peers() const;
  // The session itself (tests commit tempo and phase to it, and read them back).
  ableton::Link& link() { return *link_; }

 private:
  // Link's clock (CLOCK_MONOTONIC_RAW) less the steady clock (CLOCK_MONOTONIC),
  // measured each frame; a measurement interrupted (its two steady reads far
  // apart) is left out and the last one stays.
  void measure_offset();

  std::unique_ptr<ableton::Link> link_;
  bool discovery_ = false;
  std::int64_t offset_ns_ = 0;
  bool offset_measured_ = false;
  std::uint64_t seen_tempo_changes_ = 0, seen_taps_ = 0;
};

}  // namespace cubism::controllers
