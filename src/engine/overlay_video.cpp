#include "omnidist/engine/overlay_video.hpp"

#include <filesystem>

#include "omnidist/core/error.hpp"
#include "omnidist/core/fault.hpp"

namespace omnidist::engine {

namespace fs = std::filesystem;

OverlayVideo::OverlayVideo(std::string path, double fps) : path_(std::move(path)), fps_(fps) {
  const fs::path p(path_);
  tmp_ = (p.parent_path() / ("." + p.stem().string() + ".partial" + p.extension().string())).string();
}

OverlayVideo::~OverlayVideo() {
  std::error_code ec;
  if (!done_) fs::remove(tmp_, ec);
}

void OverlayVideo::write(const cv::Mat& frame) {
  if (!writer_.isOpened()) {
    writer_.open(tmp_, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), fps_, frame.size());
    if (!writer_.isOpened()) throw Error("cannot write video " + path_ + " (no mp4v encoder)");
  }
  writer_.write(frame);
}

bool OverlayVideo::finish(const std::string& what_else) {
  if (!writer_.isOpened()) return false;
  writer_.release();
  if (fault_requested("disk_full", path_)) fs::resize_file(tmp_, fs::file_size(tmp_) / 2);  // test-only (core/fault.hpp)
  cv::VideoCapture back(tmp_);
  cv::Mat first;
  if (!back.isOpened() || !back.read(first))
    throw Error(path_ + ": the overlay video came out unreadable (disk full?): it is removed" + what_else +
                "; free space, or give a folder on another disk with --out");
  back.release();
  fs::rename(tmp_, path_);
  done_ = true;
  return true;
}

}  // namespace omnidist::engine
