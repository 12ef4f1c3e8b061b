#pragma once
// The overlay video `detect` and `track` write: frames go to a hidden
// partial file beside the final name, which is renamed into place only when
// the whole video is written and reads back (cv::VideoWriter reports no write
// error: on a full disk the container comes out without its index). A run
// that stops half-way leaves no partial file.
#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>
#include <string>

namespace omnidist::engine {

class OverlayVideo {
 public:
  OverlayVideo(std::string path, double fps);
  ~OverlayVideo();
  OverlayVideo(const OverlayVideo&) = delete;
  OverlayVideo& operator=(const OverlayVideo&) = delete;
  /// Opens the writer (mp4v) at the first frame's size.
  void write(const cv::Mat& frame);
  /// Closes, reads it back and renames it into place; false when no frame
  /// was written. An unreadable result is an Error naming the video
  /// (`what_else`: what the caller then does not write).
  bool finish(const std::string& what_else = "");
  const std::string& path() const { return path_; }

 private:
  std::string path_, tmp_;
  double fps_;
  cv::VideoWriter writer_;
  bool done_ = false;
};

}  // namespace omnidist::engine
