#include "progress_bar.h"

#include <algorithm>
#include <cstdio>
#include <iostream>

#include <unistd.h>

namespace umf::cli {

std::string format_duration(double seconds) {
  char buf[32];
  long s = static_cast<long>(seconds + 0.5);
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", s / 3600, (s / 60) % 60);
  else if (s >= 60) std::snprintf(buf, sizeof buf, "%ldm%02lds", s / 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%lds", s);
  return buf;
}

ProgressBar::ProgressBar(std::string label, bool quiet)
    : label_(std::move(label)), quiet_(quiet), start_(std::chrono::steady_clock::now()), last_draw_(start_) {}

void ProgressBar::update(double fraction, const std::string& note) {
  if (quiet_) return;
  auto now = std::chrono::steady_clock::now();
  // Redraw a terminal 10 times a second, a log every 5 seconds, and always at the end.
  const auto interval = isatty(STDERR_FILENO) ? std::chrono::milliseconds(100) : std::chrono::milliseconds(5000);
  if (drawn_ && fraction < 1.0 && now - last_draw_ < interval) return;
  last_draw_ = now;
  drawn_ = true;
  fraction = std::clamp(fraction, 0.0, 1.0);
  double elapsed = std::chrono::duration<double>(now - start_).count();
  const int width = 30;
  int filled = static_cast<int>(fraction * width);
  std::string bar(filled, '#');
  bar.append(width - filled, '.');
  std::string eta = fraction > 0.01 ? format_duration(elapsed / fraction - elapsed) : "?";
  char line[256];
  std::snprintf(line, sizeof line, "%s [%s] %5.1f%%  %s elapsed, ETA %s  %s", label_.c_str(), bar.c_str(),
                fraction * 100.0, format_duration(elapsed).c_str(), eta.c_str(), note.c_str());
  // On a terminal redraw in place; in logs print a line per update.
  if (isatty(STDERR_FILENO)) std::cerr << "\r" << line << "\033[K" << std::flush;
  else std::cerr << line << "\n";
}

void ProgressBar::finish() {
  if (quiet_ || !drawn_) return;
  if (isatty(STDERR_FILENO)) std::cerr << "\n";
}

}  // namespace umf::cli
