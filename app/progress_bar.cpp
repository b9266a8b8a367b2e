// ProgressBar: one carriage-returned line, at most ten redraws a second.
#include "app/progress_bar.hpp"

#include <cstdio>

#include <unistd.h>

namespace cubism::app {

ProgressBar::ProgressBar(bool wanted, std::int64_t total) : active_(wanted && ::isatty(2)), total_(total) {}

void ProgressBar::update(std::int64_t done, double elapsed) {
  if (!active_ || (elapsed - last_drawn_ < 0.1 && done != total_)) return;
  last_drawn_ = elapsed;
  const double fps = elapsed > 0 ? static_cast<double>(done) / elapsed : 0.0;
  if (total_ > 0) {
    constexpr int kWidth = 30;
    const double fraction = static_cast<double>(done) / static_cast<double>(total_);
    const int filled = static_cast<int>(fraction * kWidth);
    char bar[kWidth + 1];
    for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '=' : (i == filled ? '>' : ' ');
    bar[kWidth] = '\0';
    const double left = fps > 0 ? static_cast<double>(total_ - done) / fps : 0.0;
    std::fprintf(stderr, "\r[%s] %lld/%lld frames  %6.1f fps  %d:%02d left ", bar, static_cast<long long>(done),
                 static_cast<long long>(total_), fps, static_cast<int>(left) / 60, static_cast<int>(left) % 60);
  } else {
    std::fprintf(stderr, "\r%lld frames  %6.1f fps ", static_cast<long long>(done), fps);
  }
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (active_ && last_drawn_ >= 0) std::fputc('\n', stderr);
}

}  // namespace cubism::app
