#pragma once
// Helpers shared by the CLI tests (header-only).
#include <sys/wait.h>

#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "test_support.hpp"

namespace omnidist::test {
// A dataset whose images differ (noise) but whose label files are the same
// boxes, so every image has the same number of matched anchors under
// 3-positive assignment: the per-rank means of the box / class / distance
// terms then average exactly to the global batch's mean, and the DDP check
// can be exact for the real YOLO loss.
inline std::string write_equal_count_dataset(const std::filesystem::path& d, int n) {
  std::filesystem::create_directories(d / "images/train");
  cv::RNG rng(7);
  for (int i = 0; i < n; ++i) {
    cv::Mat img(64, 64, CV_8UC3);
    rng.fill(img, cv::RNG::UNIFORM, 0, 255);
    char stem[16];
    std::snprintf(stem, sizeof stem, "%03d", i);
    cv::imwrite((d / "images/train" / (std::string(stem) + ".png")).string(), img);
    omnidist::test::write_text(d / "labels/train" / (std::string(stem) + ".txt"),
                               "0 0.30 0.30 0.20 0.25 " + std::to_string(2.0 + i) + "\n1 0.70 0.62 0.30 0.22 " +
                                   std::to_string(9.0 - 0.5 * i) + "\n");
  }
  omnidist::test::write_text(d / "dataset.yaml", "names: [a, b]\ntrain: images/train\nval: images/train\nd_max: 10\n");
  return (d / "dataset.yaml").string();
}

/// Runs a shell command; exit code and everything it printed (stdout + stderr).
inline std::pair<int, std::string> run_capture(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return {127, "popen failed"};
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  int s = ::pclose(p);
  return {WIFEXITED(s) ? WEXITSTATUS(s) : 128, out};
}

/// Runs a command (a program and its arguments, e.g. `env K=V omnidist ...`,
/// with redirections at most) under a watchdog (coreutils `timeout`): a command
/// still running after `seconds` gets SIGTERM (which the --nproc launcher
/// forwards), then SIGKILL 20 s later, and the calling test fails naming it
/// instead of hanging the suite. The bound is a hang detector, set far above
/// the command's normal time on a loaded machine; it measures nothing.
inline std::pair<int, std::string> run_watched(const std::string& cmd, int seconds = 600) {
  auto r = run_capture("timeout -k 20 " + std::to_string(seconds) + " " + cmd);
  if (r.first == 124 || r.first == 137) {
    INFO(r.second);
    FAIL("hung: still running after " << seconds << " s, killed by the watchdog: " << cmd);
  }
  return r;
}

}  // namespace omnidist::test
