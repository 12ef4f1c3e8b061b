// Detection and tracking with distances through OmniDist's C++ API
// (omnidist/omnidist.hpp): every frame of a video or a folder of images goes
// through the detector, then the tracker, and each object and track is
// printed as one line:
//   object <frame> <class> <name> <score> <x1> <y1> <x2> <y2> <distance m | ->
//   track <frame index> <id> <class> <score> <x1> <y1> <x2> <y2> <distance m | -> <range rate m/s>
// <frame> is an image's stem, or <video stem>_<index> (as omnidist detect's
// detections.jsonl keys them).
//
//   omnidist_detect_track WEIGHTS SOURCE [--fps F] [--conf C] [key=value ...]
// --fps: the frame rate of a folder of images (default 10; a video gives its
// own); --conf: the detector's threshold (default 0.1, which the tracker's
// second stage needs); key=value: any other setting (track.high_thresh=0.6, ...).
#include <omnidist/omnidist.hpp>

#include <algorithm>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <vector>

namespace fs = std::filesystem;

namespace {

std::string metres(const std::optional<float>& d) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.9g", d ? double(*d) : 0.0);
  return d ? buf : "-";
}

void print(const std::string& frame, const std::vector<omnidist::Object>& objects) {
  for (const auto& o : objects)
    std::printf("object %s %d %s %.9g %.9g %.9g %.9g %.9g %s\n", frame.c_str(), o.cls, o.name.c_str(), o.score,
                o.box.x1, o.box.y1, o.box.x2, o.box.y2, metres(o.distance).c_str());
}

void print(long k, const std::vector<omnidist::Track>& tracks) {
  for (const auto& t : tracks)
    std::printf("track %ld %d %d %.9g %.9g %.9g %.9g %.9g %s %.9g\n", k, t.id, t.cls, t.score, t.box.x1, t.box.y1,
                t.box.x2, t.box.y2, metres(t.distance).c_str(), t.range_rate);
}

}  // namespace

int main(int argc, char** argv) try {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s WEIGHTS SOURCE [--fps F] [--conf C] [key=value ...]\n", argv[0]);
    return 2;
  }
  const std::string weights = argv[1], source = argv[2];
  double fps = 10;
  omnidist::DetectorOptions options;
  options.conf = 0.1;
  for (int i = 3; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--fps" && i + 1 < argc) fps = std::stod(argv[++i]);
    else if (a == "--conf" && i + 1 < argc) options.conf = std::stod(argv[++i]);
    else options.overrides.push_back(a);  // key=value
  }
  omnidist::Detector detector(weights, options);

  if (fs::is_directory(source)) {  // a folder of frames, in name order
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(source)) {
      const std::string ext = e.path().extension().string();
      if (ext == ".jpg" || ext == ".png") files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    omnidist::Tracker tracker(detector, {fps, {}});
    for (size_t k = 0; k < files.size(); ++k) {
      const auto objects = detector.detect(cv::imread(files[k].string(), cv::IMREAD_COLOR));
      print(files[k].stem().string(), objects);
      print(long(k), tracker.update(objects, double(k) / fps));
    }
    return 0;
  }
  cv::VideoCapture video(source);
  if (!video.isOpened()) throw std::runtime_error(source + ": not a folder or a readable video");
  if (video.get(cv::CAP_PROP_FPS) > 0) fps = video.get(cv::CAP_PROP_FPS);
  omnidist::Tracker tracker(detector, {fps, {}});
  const std::string stem = fs::path(source).stem().string();
  cv::Mat frame;
  for (long k = 0; video.read(frame); ++k) {
    const auto objects = detector.detect(frame);
    char key[16];
    std::snprintf(key, sizeof key, "_%06ld", k);
    print(stem + key, objects);
    print(k, tracker.update(objects, double(k) / fps));
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "error: %s\n", e.what());
  return 1;
}
