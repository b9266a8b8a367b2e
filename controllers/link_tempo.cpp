#include "controllers/link_tempo.hpp"

#include <ableton/Link.hpp>
#include <cmath>

namespace cubism::controllers {

namespace {
constexpr std::int64_t kMostOffsetSpreadNs = 100'000;  // 0.1 ms between the two steady reads

std::int64_t steady_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
}  // namespace

LinkTempo::LinkTempo(double bpm, bool discovery) : link_(std::make_unique<ableton::Link>(bpm)), discovery_(discovery) {
  if (discovery) link_->enable(true);
}

LinkTempo::~LinkTempo() {
  if (discovery_) link_->enable(false);
}

std::size_t LinkTempo::peers() const { return link_->numPeers(); }

void LinkTempo::measure_offset() {
  const std::int64_t before = steady_ns();
  const std::int64_t link_ns = static_cast<std::int64_t>(link_->clock().micros().count()) * 1000;
  const std::int64_t after = steady_ns();
  if (offset_measured_ && after - before > kMostOffsetSpreadNs) return;
  offset_ns_ = link_ns - before / 2 - after / 2;
  offset_measured_ = true;
}

void LinkTempo::update(Tempo& tempo, std::int64_t now_ns) {
  measure_offset();
  update(tempo, now_ns, std::chrono::microseconds((now_ns + offset_ns_) / 1000));
}

void LinkTempo::update(Tempo& tempo, std::int64_t now_ns, std::chrono::microseconds link_now) {
  auto state = link_->captureAppSessionState();
  bool changed = false;
  if (tempo.tempo_changes() != seen_tempo_changes_) {
    seen_tempo_changes_ = tempo.tempo_changes();
    state.setTempo(tempo.bpm(), link_now);
    changed = true;
  }
  if (tempo.taps() != seen_taps_) {
    seen_taps_ = tempo.taps();
    if (link_->numPeers() == 0) {  // alone: the beat lands on the tap, as without Link
      const auto tap = link_now - std::chrono::duration_cast<std::chrono::microseconds>(
                                      std::chrono::nanoseconds(now_ns - tempo.last_tap_ns()));
      state.requestBeatAtTime(std::round(state.beatAtTime(tap, kQuantum)), tap, kQuantum);
      changed = true;
    }
  }
  if (changed) link_->commitAppSessionState(state);
  tempo.follow(now_ns, state.tempo(), state.beatAtTime(link_now, kQuantum));
}

}  // namespace cubism::controllers
