#include "omnidist/core/progress.hpp"

#include <fmt/format.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>

namespace omnidist {

ProgressBar::ProgressBar(std::string label, int64_t total, std::string unit)
    : label_(std::move(label)), unit_(std::move(unit)), total_(total),
      start_(std::chrono::steady_clock::now()), last_draw_(start_),
      tty_(::isatty(STDERR_FILENO) != 0) {}

ProgressBar::~ProgressBar() {
  if (!finished_) finish();
}

double ProgressBar::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

double ProgressBar::rate() const {
  double e = elapsed_s();
  return e > 0 ? done_ / e : 0.0;
}

std::string ProgressBar::format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  long t = std::lround(s);
  if (t >= 3600) return fmt::format("{}:{:02}:{:02}", t / 3600, (t / 60) % 60, t % 60);
  return fmt::format("{:02}:{:02}", t / 60, t % 60);
}

std::string ProgressBar::render(int width) const {
  double frac = total_ > 0 ? std::min(1.0, double(done_) / total_) : 0.0;
  int fill = static_cast<int>(frac * width);
  std::string bar(fill, '#');
  bar += std::string(width - fill, '.');
  double r = rate();
  double eta = (r > 0 && total_ > 0) ? (total_ - done_) / r : NAN;
  std::string line = fmt::format("{} [{}] {}/{} {:.2f} {}/s ETA {} ({})", label_, bar, static_cast<long long>(done_),
                                 static_cast<long long>(total_), r, unit_, format_duration(eta),
                                 format_duration(elapsed_s()));
  if (!suffix_.empty()) line += "  " + suffix_;
  return line;
}

void ProgressBar::update(int64_t n, const std::string& suffix) {
  done_ += n;
  if (!suffix.empty()) suffix_ = suffix;
  auto now = std::chrono::steady_clock::now();
  if (tty_) {
    if (now - last_draw_ > std::chrono::milliseconds(100) || done_ >= total_) {
      std::fprintf(stderr, "\r\033[K%s", render().c_str());
      std::fflush(stderr);
      last_draw_ = now;
    }
  } else if (total_ > 0) {
    // Non-terminal (CI, log files): a plain line every 25%.
    int64_t pct = done_ * 4 / total_;
    if (pct != last_plain_pct_) {
      last_plain_pct_ = pct;
      std::fprintf(stderr, "%s\n", render().c_str());
    }
  }
}

void ProgressBar::finish() {
  if (finished_) return;
  finished_ = true;
  if (tty_) std::fprintf(stderr, "\r\033[K%s\n", render().c_str());
}

}  // namespace omnidist
