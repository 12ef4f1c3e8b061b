#include "omnidist/engine/overlay_video.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>
#include <vector>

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

void OverlayVideo::open(const cv::Size& size) {
  // H.264 plays in browsers; MPEG-4 Part 2 (mp4v) is what every OpenCV build
  // writes. H.264 (4:2:0) needs an even width and height.
  struct Codec {
    const char* fourcc;
    const char* name;
  };
  std::vector<Codec> codecs;
  if (size.width % 2 == 0 && size.height % 2 == 0) codecs = {{"avc1", "H.264 (avc1)"}, {"H264", "H.264 (H264)"}};
  codecs.push_back({"mp4v", "MPEG-4 Part 2 (mp4v)"});
  for (const auto& c : codecs) {
    if (!allow_h264_ && c.fourcc[0] != 'm') continue;
    const auto f = c.fourcc;
    if (writer_.open(tmp_, cv::VideoWriter::fourcc(f[0], f[1], f[2], f[3]), fps_, size)) {
      codec_ = c.name;
      const bool even = size.width % 2 == 0 && size.height % 2 == 0;
      const char* why = c.fourcc[0] != 'm' || !allow_h264_ ? ""
                        : even ? " (this OpenCV build writes no H.264: browsers may not play it; VLC and ffmpeg do)"
                               : " (H.264 needs an even width and height: browsers may not play it)";
      spdlog::info("{}: writing the overlay video as {}{}", path_, codec_, why);
      return;
    }
  }
  throw Error("cannot write video " + path_ + " (no H.264 or mp4v encoder in this OpenCV build)");
}

void OverlayVideo::write(const cv::Mat& frame) {
  if (!writer_.isOpened()) open(frame.size());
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
