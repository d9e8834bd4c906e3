// A one-line progress bar on stderr with rate and ETA, for long commands.
#pragma once

#include <chrono>
#include <string>

namespace umf::cli {

class ProgressBar {
 public:
  explicit ProgressBar(std::string label, bool quiet = false);
  // fraction in [0, 1]; note is shown after the bar (e.g. a stage or a loss).
  void update(double fraction, const std::string& note = "");
  void finish();

 private:
  std::string label_;
  bool quiet_;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool drawn_ = false;
};

// "1h02m", "3m05s", "12s"
std::string format_duration(double seconds);

}  // namespace umf::cli
