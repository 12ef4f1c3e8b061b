#pragma once
// The overlay video `detect` and `track` write: frames go to a hidden
// partial file beside the final name, which is renamed into place only when
// the whole video is written and reads back (cv::VideoWriter reports no write
// error: on a full disk the container comes out without its index). A run
// that stops half-way leaves no partial file. The codec is H.264 where the
// OpenCV build's writer has it (fourcc avc1, then H264), else MPEG-4 Part 2
// (mp4v); the log says which.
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
  /// Opens the writer at the first frame's size (H.264, else mp4v).
  void write(const cv::Mat& frame);
  /// The codec written, e.g. "H.264 (avc1)" ("" before the first frame).
  const std::string& codec() const { return codec_; }
  /// false: write mp4v even where H.264 is available.
  void allow_h264(bool on) { allow_h264_ = on; }
  /// Closes, reads it back and renames it into place; false when no frame
  /// was written. An unreadable result is an Error naming the video
  /// (`what_else`: what the caller then does not write).
  bool finish(const std::string& what_else = "");
  const std::string& path() const { return path_; }

 private:
  void open(const cv::Size& size);
  std::string path_, tmp_, codec_;
  double fps_;
  bool allow_h264_ = true;
  cv::VideoWriter writer_;
  bool done_ = false;
};

}  // namespace omnidist::engine
