// `omnidist track`'s engine on real files: frames with two coloured squares
// that move (a folder with its seqinfo.ini, and an mp4 video), a detector
// that finds the squares by their colour, the tracker, and what it writes —
// tracks.txt read back, tracks.jsonl, the overlay video — then eval-track's
// scoring of those files against the true tracks.
#include "catch_torch.hpp"

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "omnidist/core/config.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/engine/predictor.hpp"
#include "omnidist/engine/track_source.hpp"
#include "omnidist/track/mot_io.hpp"
#include "omnidist/track/track_eval.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace omnidist;

namespace {

constexpr int kFrames = 12, kSize = 128;

// Square k (0: red, 1: green) in frame f: centre and true distance.
cv::Point2f centre(int k, int f) { return k == 0 ? cv::Point2f(20.0f + 6 * f, 40) : cv::Point2f(108.0f - 6 * f, 90); }
float truth_distance(int k, int f) { return k == 0 ? 10.0f - 0.2f * f : 6.0f + 0.1f * f; }

cv::Mat frame(int f) {
  cv::Mat img(kSize, kSize, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int k = 0; k < 2; ++k) {
    const auto c = centre(k, f);
    cv::rectangle(img, cv::Rect(int(c.x) - 8, int(c.y) - 8, 16, 16), k == 0 ? cv::Scalar(0, 0, 255) : cv::Scalar(0, 255, 0),
                  cv::FILLED);
  }
  return img;
}

// Finds the red and the green square (channels 0 and 1 of the RGB input)
// and reports each as one decoded row: box, objectness, class score, and
// the true distance of the frame it is called for (calls come in order).
engine::DecodedBackend square_detector(int* calls) {
  engine::DecodedBackend b;
  b.layout = model::AnchorLayout::of(1, true), b.width = b.height = kSize;
  b.forward = [calls](const torch::Tensor& x) {
    const int f = (*calls)++;
    auto rows = torch::zeros({1, 2, 7});
    for (int k = 0; k < 2; ++k) {
      auto nz = (x[0][k] > 0.5).nonzero();
      if (nz.size(0) == 0) continue;
      const auto lo = std::get<0>(nz.min(0)), hi = std::get<0>(nz.max(0));
      const float y1 = lo[0].item<float>(), x1 = lo[1].item<float>(), y2 = hi[0].item<float>() + 1, x2 = hi[1].item<float>() + 1;
      rows[0][k] = torch::tensor({0.5f * (x1 + x2), 0.5f * (y1 + y2), x2 - x1, y2 - y1, 0.95f, 1.0f, truth_distance(k, f)});
    }
    return rows;
  };
  return b;
}

std::vector<track::MotBox> truth() {
  std::vector<track::MotBox> gt;
  for (int f = 0; f < kFrames; ++f)
    for (int k = 0; k < 2; ++k) {
      track::MotBox b;
      b.frame = f + 1, b.id = k + 1;
      const auto c = centre(k, f);
      b.x = float(int(c.x) - 8), b.y = float(int(c.y) - 8), b.w = b.h = 16;
      b.distance = truth_distance(k, f);
      b.range_rate = k == 0 ? -0.2f * 5 : 0.1f * 5;  // per frame × 5 fps
      gt.push_back(b);
    }
  return gt;
}

}  // namespace

TEST_CASE("track a folder of frames: MOT rows, JSON lines, overlay, and their scores", "[track][engine]") {
  const fs::path dir = test::temp_dir("track_source");
  fs::create_directories(dir / "seq/img1");
  for (int f = 0; f < kFrames; ++f) cv::imwrite((dir / "seq/img1" / cv::format("%06d.png", f + 1)).string(), frame(f));
  std::ofstream(dir / "seq/seqinfo.ini") << "[Sequence]\nname=seq\nimDir=img1\nframeRate=5\nseqLength=12\n";
  fs::create_directories(dir / "seq/gt");
  track::write_mot_file((dir / "seq/gt/gt.txt").string(), truth(), /*ground_truth=*/true);

  int calls = 0;
  engine::PredictOptions po;
  po.conf = 0.1;
  engine::Predictor p(square_detector(&calls), po, {"square"});
  const Config cfg = Config::defaults();
  engine::TrackRunOptions o;
  o.progress = false;
  const auto s = engine::track_source(p, cfg, (dir / "seq/img1").string(), (dir / "out").string(), o);
  CHECK(s.fps == 5);  // from seqinfo.ini
  CHECK(s.frames == kFrames);
  CHECK(s.tracks == 2);
  CHECK(s.track_rows == 2 * kFrames);
  CHECK(s.dropped == 0);

  // tracks.txt reads back: two ids, each on its square, with the distance columns.
  const auto rows = track::read_mot_file(s.mot, /*ground_truth=*/false);
  REQUIRE(rows.size() == size_t(2 * kFrames));
  for (const auto& r : rows) {
    const int k = std::abs(r.x + r.w / 2 - centre(0, r.frame - 1).x) < 4 ? 0 : 1;
    CHECK(std::abs(r.y + r.h / 2 - centre(k, r.frame - 1).y) < 3);
    CHECK(r.distance == Approx(truth_distance(k, r.frame - 1)).margin(0.6));
  }
  // tracks.jsonl: one line per frame with the per-frame (measured) distance.
  std::ifstream in(s.jsonl);
  std::string line;
  int lines = 0;
  while (std::getline(in, line)) {
    const Json j = Json::parse(line);
    CHECK(j.at("frame").get<int>() == lines + 1);
    CHECK(j.at("time").get<double>() == Approx(lines / 5.0));
    for (const auto& t : j.at("tracks")) CHECK(t.contains("measured_distance"));
    ++lines;
  }
  CHECK(lines == kFrames);
  // The overlay: a readable video of every frame.
  cv::VideoCapture v(s.video);
  REQUIRE(v.isOpened());
  CHECK(static_cast<int>(v.get(cv::CAP_PROP_FRAME_COUNT)) == kFrames);

  // Scored against the true tracks: perfect identities; the per-frame
  // distances are exact, so the tracked ones can only be as good or worse.
  const auto r = track::evaluate_track_files((dir / "seq").string(), (dir / "out").string(), {0, 8, 12});
  CHECK(r.mot.clear.mota == Approx(1));
  CHECK(r.mot.identity.idf1 == Approx(1));
  CHECK(r.mot.clear.idsw == 0);
  CHECK(r.per_frame.n == 2 * kFrames);
  CHECK(r.per_frame.abs_err() == Approx(0).margin(1e-5));
  CHECK(r.tracked.abs_err() < 0.5);
  CHECK(r.rate_n == 2 * kFrames);
  CHECK(r.bins.size() == 2);
  CHECK(r.bins[0].tracked.n + r.bins[1].tracked.n == 2 * kFrames);
}

TEST_CASE("track a video and an undecodable frame is stepped over and counted", "[track][engine]") {
  const fs::path dir = test::temp_dir("track_video");
  {
    cv::VideoWriter w((dir / "clip.mp4").string(), cv::VideoWriter::fourcc('m', 'p', '4', 'v'), 5, {kSize, kSize});
    REQUIRE(w.isOpened());
    for (int f = 0; f < kFrames; ++f) w.write(frame(f));
  }
  int calls = 0;
  engine::PredictOptions po;
  po.conf = 0.1;
  engine::Predictor p(square_detector(&calls), po, {"square"});
  engine::TrackRunOptions o;
  o.progress = false;
  o.save_video = false;
  auto s = engine::track_source(p, Config::defaults(), (dir / "clip.mp4").string(), (dir / "out").string(), o);
  CHECK(s.fps == Approx(5));
  CHECK(s.frames == kFrames);
  CHECK(s.tracks == 2);
  CHECK(s.video.empty());

  // A folder with one damaged frame: the tracker steps over it, ids hold.
  fs::create_directories(dir / "frames");
  for (int f = 0; f < kFrames; ++f) cv::imwrite((dir / "frames" / cv::format("%06d.png", f + 1)).string(), frame(f));
  std::ofstream(dir / "frames/000006.png", std::ios::trunc) << "not a png";
  calls = 0;
  o.fps = 5;
  s = engine::track_source(p, Config::defaults(), (dir / "frames").string(), (dir / "out2").string(), o);
  CHECK(s.frames == kFrames - 1);
  CHECK(s.dropped == 1);
  CHECK(s.tracks == 2);
  REQUIRE(!s.warnings.empty());
  CHECK_THAT(s.warnings[0], Catch::Contains("stepped over"));
}

TEST_CASE("track precomputed detections (MOT det.txt with distances)", "[track][engine]") {
  const fs::path dir = test::temp_dir("track_dets");
  fs::create_directories(dir / "seq/det");
  fs::create_directories(dir / "seq/gt");
  std::ofstream(dir / "seq/seqinfo.ini") << "[Sequence]\nframeRate=5\n";
  const auto gt = truth();
  track::write_mot_file((dir / "seq/gt/gt.txt").string(), gt, /*ground_truth=*/true);
  {
    std::ofstream det(dir / "seq/det/det.txt");
    for (const auto& b : gt)
      if (!(b.id == 2 && b.frame == 6))  // one miss: the track coasts over it
        det << b.frame << ",-1," << b.x << "," << b.y << "," << b.w << "," << b.h << ",0.9,-1,-1,-1," << b.distance << "\n";
  }
  engine::TrackRunOptions o;
  o.progress = false;
  const auto s = engine::track_detections((dir / "seq/det/det.txt").string(), Config::defaults(), (dir / "out").string(), o);
  CHECK(s.fps == 5);  // from the sequence's seqinfo.ini
  CHECK(s.frames == kFrames);
  CHECK(s.tracks == 2);
  const auto r = track::evaluate_track_files((dir / "seq").string(), (dir / "out").string(), {});
  CHECK(r.mot.clear.idsw == 0);
  CHECK(r.mot.clear.fn == 1);
  CHECK(r.mot.identity.idf1 > 0.95);
  CHECK_THROWS_WITH(track::read_mot_file((dir / "seq/det/det.txt").string(), false), Catch::Contains("det.txt:1"));
}

TEST_CASE("track --detections: bad frame rates and frames past the sequence are errors", "[track][engine][inputs]") {
  const fs::path dir = test::temp_dir("track_dets_bad");
  fs::create_directories(dir / "seq/det");
  std::ofstream(dir / "seq/seqinfo.ini") << "[Sequence]\nframeRate=5\nseqLength=3\n";
  const std::string det = (dir / "seq/det/det.txt").string(), out = (dir / "out").string();
  std::ofstream(det) << "1,-1,0,0,10,10,0.9,-1,-1,-1,5\n4,-1,0,0,10,10,0.9,-1,-1,-1,5\n";
  engine::TrackRunOptions o;
  o.progress = false;
  CHECK_THROWS_WITH(engine::track_detections(det, Config::defaults(), out, o),
                    Catch::Contains("det.txt:2") && Catch::Contains("seqLength"));
  std::ofstream(det) << "1,-1,0,0,10,10,0.9,-1,-1,-1,5\n3,-1,0,0,10,10,0.9,-1,-1,-1,5\n";
  CHECK(engine::track_detections(det, Config::defaults(), out, o).fps == 5);
  for (double bad : {1e-100, -5.0, double(NAN)}) {
    o.fps = bad;
    CHECK_THROWS_WITH(engine::track_detections(det, Config::defaults(), out, o), Catch::Contains("--fps"));
  }
  o.fps = 0;
  CHECK_THROWS_WITH(engine::track_detections(det, Config::defaults({"track.fps=1e-100"}), out, o),
                    Catch::Contains("track.fps"));
  std::ofstream(dir / "seq/seqinfo.ini") << "[Sequence]\nframeRate=nan\n";
  CHECK_THROWS_WITH(engine::track_detections(det, Config::defaults(), out, o),
                    Catch::Contains("seqinfo.ini:2") && Catch::Contains("frameRate"));
}

TEST_CASE("track --detections: the ground filter through the sequence's calibration", "[track][engine][ground]") {
  // A level equidistant camera 2 m up; one object walking along y = 6 m
  // towards the closest approach at x = 0, its box's corner at the foot pixel.
  const fs::path dir = test::temp_dir("track_dets_ground");
  fs::create_directories(dir / "seq/det");
  geometry::Calibration cal;
  cal.lens = geometry::Lens::equidistant(100);
  cal.cx = cal.cy = 256, cal.width = cal.height = 512, cal.camera_height = 2;
  geometry::write_calibration((dir / "seq/calibration.yaml").string(), cal);
  std::ofstream(dir / "seq/seqinfo.ini") << "[Sequence]\nframeRate=10\n";
  {
    std::ofstream det(dir / "seq/det/det.txt");
    for (int f = 1; f <= 20; ++f) {
      const double x = 12 - 0.3 * (f - 1);
      const auto px = cal.camera().world_to_pixel(Eigen::Vector3d(x, 6, 2));
      REQUIRE(px);
      det << f << ",-1," << px->x() << "," << px->y() << ",30,50,0.9,-1,-1,-1," << std::hypot(x, 6.0) << "\n";
    }
  }
  engine::TrackRunOptions o;
  o.progress = false;
  const auto s = engine::track_detections((dir / "seq/det/det.txt").string(), Config::defaults(), (dir / "out").string(), o);
  CHECK(s.filter == "ground");
  CHECK(fs::path(s.calibration).filename() == "calibration.yaml");
  CHECK(s.gated == 0);
  std::ifstream in(dir / "out/tracks.jsonl");
  std::string line, last;
  while (std::getline(in, line)) last = line;
  const Json t = parse_json(last, "tracks.jsonl").at("tracks").at(0);
  const double x = 12 - 0.3 * 19;
  CHECK(t.at("cpa_distance").get<double>() == Approx(6).margin(0.4));
  CHECK(t.at("cpa_time").get<double>() == Approx(x / 3).margin(0.3));
  CHECK(t.at("bearing").get<double>() == Approx(std::atan2(6, x)).margin(0.02));
  CHECK(t.at("ttc").is_number());
  // track.filter=range: the range alone, no closest approach.
  const auto r = engine::track_detections((dir / "seq/det/det.txt").string(), Config::defaults({"track.filter=range"}),
                                          (dir / "out2").string(), o);
  CHECK(r.filter == "range");
}
