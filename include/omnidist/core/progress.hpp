#pragma once
// Terminal progress bar with rate and ETA, e.g.
//   epoch 3/50 [#########.........] 120/256  41.2 it/s  ETA 00:03  loss 0.41
// Redraws at most 10×/s; prints plain lines when stderr is not a terminal.
#include <chrono>
#include <cstdint>
#include <string>

namespace omnidist {

class ProgressBar {
 public:
  ProgressBar(std::string label, int64_t total, std::string unit = "it");
  ~ProgressBar();
  /// Advance by n and set a free-form suffix (e.g. current losses).
  void update(int64_t n = 1, const std::string& suffix = "");
  void finish();
  double rate() const;  ///< units per second so far
  double elapsed_s() const;
  /// "mm:ss" or "h:mm:ss"
  static std::string format_duration(double seconds);
  /// The line that would be drawn now (exposed for tests).
  std::string render(int width = 30) const;

 private:
  std::string label_, unit_, suffix_;
  int64_t total_, done_ = 0;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool tty_, finished_ = false;
  int64_t last_plain_pct_ = -1;
};

}  // namespace omnidist
