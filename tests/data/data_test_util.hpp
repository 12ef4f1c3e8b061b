#pragma once
// Helpers for the data tests: a unique temp folder removed at scope exit, and
// tiny images with a filled shape whose mask is the ground truth.
#include <opencv2/imgproc.hpp>

#include <atomic>
#include <filesystem>
#include <random>
#include <string>
#include <unistd.h>

namespace omnidist::data::test {

struct TempDir {
  std::filesystem::path path;
  explicit TempDir(const std::string& tag = "data") {
    static std::atomic<int> counter{0};
    path = std::filesystem::temp_directory_path() /
           ("omnidist-" + tag + "-" + std::to_string(::getpid()) + "-" +
            std::to_string(counter++));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  std::string str() const { return path.string(); }
  std::string operator/(const std::string& rel) const { return (path / rel).string(); }
};

/// Tight box (continuous coordinates) of the pixels of `mask` above 127.
inline cv::Rect2f mask_box(const cv::Mat& mask) {
  cv::Mat nz;
  cv::findNonZero(mask > 127, nz);
  if (nz.empty()) return {};
  cv::Rect r = cv::boundingRect(nz);
  return cv::Rect2f(float(r.x), float(r.y), float(r.width), float(r.height));
}

}  // namespace omnidist::data::test
