// ProgressBar: one carriage-returned line, at most ten redraws a second.
#include "app/progress_bar.hpp"

#include <atomic>
#include <cmath>
#include <csignal>
#include <cstdio>

#include <unistd.h>

namespace cubism::app {

namespace {
// How long after the first frame, and how many frames, before a rate is told.
constexpr double kSettleSeconds = 1.0;
constexpr std::int64_t kSettleFrames = 1;

// Ctrl-C (or a kill) while a bar is drawn: its line is ended before the
// signal does what it would have done, so the shell's prompt starts on a line
// of its own. Only where the signal had its default action.
std::atomic<bool> g_line_open{false};
static_assert(std::atomic<bool>::is_always_lock_free);  // read in a signal handler
constexpr int kEndingSignals[] = {SIGINT, SIGTERM};

extern "C" void end_the_line_and_go_on(int signal) {
  if (g_line_open.exchange(false)) {
    const char newline = '\n';
    [[maybe_unused]] const ssize_t written = ::write(2, &newline, 1);
  }
  std::signal(signal, SIG_DFL);
  std::raise(signal);
}

void catch_ending_signals(bool on) {
  for (const int signal : kEndingSignals) {
    struct sigaction now {};
    if (::sigaction(signal, nullptr, &now) != 0) continue;
    if (on && now.sa_handler == SIG_DFL) std::signal(signal, end_the_line_and_go_on);
    if (!on && now.sa_handler == end_the_line_and_go_on) std::signal(signal, SIG_DFL);
  }
}
}  // namespace

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0 || seconds > 1e9) return "--:--";
  const auto whole = static_cast<long long>(std::llround(seconds));
  char text[32];
  if (whole >= 3600)
    std::snprintf(text, sizeof text, "%lld:%02lld:%02lld", whole / 3600, whole / 60 % 60, whole % 60);
  else
    std::snprintf(text, sizeof text, "%lld:%02lld", whole / 60, whole % 60);
  return text;
}

ProgressBar::ProgressBar(bool wanted, std::int64_t total) : active_(wanted && ::isatty(2)), total_(total) {
  if (active_) catch_ending_signals(true);
}

ProgressBar::~ProgressBar() { finish(); }

std::string ProgressBar::line(std::int64_t done, double elapsed) {
  if (first_done_ < 0) {
    first_done_ = done;
    first_elapsed_ = elapsed;
  }
  const double since = elapsed - first_elapsed_;
  const std::int64_t frames_since = done - first_done_;
  // The last frame's line stays on screen: its rate is the whole run's, however short.
  const bool last = total_ > 0 && done >= total_;
  const bool settled = frames_since >= kSettleFrames && (since >= kSettleSeconds || (last && since > 0));
  const double fps = settled ? static_cast<double>(frames_since) / since : 0.0;
  char fps_text[32];
  if (settled) std::snprintf(fps_text, sizeof fps_text, "%6.1f", fps);
  else std::snprintf(fps_text, sizeof fps_text, "%6s", "--");
  char text[160];
  if (total_ > 0) {
    constexpr int kWidth = 30;
    const double fraction = static_cast<double>(done) / static_cast<double>(total_);
    const int filled = static_cast<int>(std::fmin(fraction, 1.0) * kWidth);
    char bar[kWidth + 1];
    for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '=' : (i == filled ? '>' : ' ');
    bar[kWidth] = '\0';
    const std::string left = last           ? format_duration(0)
                             : settled      ? format_duration(static_cast<double>(total_ - done) / fps)
                                            : "--:--";
    std::snprintf(text, sizeof text, "[%s] %lld/%lld frames  %s fps  %5s left", bar, static_cast<long long>(done),
                  static_cast<long long>(total_), fps_text, left.c_str());
  } else {
    std::snprintf(text, sizeof text, "%lld frames  %s fps", static_cast<long long>(done), fps_text);
  }
  return text;
}

void ProgressBar::update(std::int64_t done, double elapsed) {
  if (!active_ || ended_) return;
  if (first_done_ >= 0 && elapsed - last_drawn_ < 0.1 && done != total_) return;
  last_drawn_ = elapsed;
  // "\033[K": the rest of a longer line drawn before goes.
  g_line_open.store(true);  // before the line shows: a signal the moment it does ends it
  std::fprintf(stderr, "\r%s\033[K", line(done, elapsed).c_str());
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (active_ && !ended_) {
    if (g_line_open.exchange(false)) {
      std::fputc('\n', stderr);
      std::fflush(stderr);
    }
    catch_ending_signals(false);
  }
  ended_ = true;
}

}  // namespace cubism::app
