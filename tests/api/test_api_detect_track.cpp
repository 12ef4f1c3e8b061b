// The public C++ API (omnidist/omnidist.hpp, linked as libomnidist alone)
// against the command line on the same tiny checkpoint and images
// (tests/api/make_fixture.sh): Detector::detect gives exactly
// `omnidist detect`'s detections.jsonl, Tracker::update exactly
// `omnidist track`'s tracks.jsonl; time gaps and repeats step the tracker as
// empty and skipped frames; bad input is an error naming it.
#include <catch2/catch.hpp>

#include <algorithm>
#include <filesystem>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

#include "api/api_fixture.hpp"
#include "omnidist/omnidist.hpp"

namespace fs = std::filesystem;
using omnidist::test::ApiFixture;
using omnidist::test::as_float;

namespace {

std::vector<fs::path> sorted_images(const fs::path& dir) {
  std::vector<fs::path> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".png" || e.path().extension() == ".jpg") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

void check_same_object(const omnidist::Object& o, const nlohmann::json& j) {
  CHECK(o.cls == j.at("class").get<int>());
  CHECK(o.name == j.at("name").get<std::string>());
  CHECK(o.score == as_float(j.at("score")));
  const auto& b = j.at("bbox");
  CHECK(o.box.x1 == as_float(b[0]));
  CHECK(o.box.y1 == as_float(b[1]));
  CHECK(o.box.x2 == as_float(b[2]));
  CHECK(o.box.y2 == as_float(b[3]));
  REQUIRE(o.distance.has_value() == j.contains("distance"));
  if (o.distance) CHECK(*o.distance == as_float(j.at("distance")));
  REQUIRE(o.interval.has_value() == j.contains("distance_interval"));
  if (o.interval) {
    CHECK(o.interval->lo == as_float(j.at("distance_interval")[0]));
    CHECK(o.interval->hi == as_float(j.at("distance_interval")[1]));
  }
}

void check_same_track(const omnidist::Track& t, const nlohmann::json& j) {
  CHECK(t.id == j.at("id").get<int>());
  CHECK(t.cls == j.at("class").get<int>());
  CHECK(t.name == j.at("name").get<std::string>());
  CHECK(t.score == as_float(j.at("score")));
  for (int k = 0; k < 4; ++k) CHECK((&t.box.x1)[k] == as_float(j.at("box")[k]));
  REQUIRE(t.distance.has_value() == j.contains("distance"));
  if (t.distance) {
    CHECK(*t.distance == as_float(j.at("distance")));
    CHECK(t.range_sigma == as_float(j.at("distance_sigma")));
    CHECK(t.range_rate == as_float(j.at("range_rate")));
  }
  CHECK(t.measured_distance.has_value() == j.contains("measured_distance"));
  CHECK(t.age == j.at("age").get<int>());
}

}  // namespace

TEST_CASE("api: Detector::detect gives omnidist detect's detections", "[api]") {
  const ApiFixture f = ApiFixture::open();
  REQUIRE(f.ready());
  std::map<std::string, std::vector<nlohmann::json>> cli;
  for (const auto& j : omnidist::test::read_json_lines(f.dir / "cli/detect/detections.jsonl"))
    cli[j.at("image").get<std::string>()].push_back(j);

  omnidist::DetectorOptions o;
  o.conf = std::stod(f.get("CONF"));
  o.precision = f.get("PRECISION");
  omnidist::Detector det(f.get("WEIGHTS"), o);
  CHECK(det.names() == std::vector<std::string>{"person", "car"});
  std::vector<cv::Mat> batch;
  size_t n = 0;
  for (const auto& p : sorted_images(f.get("IMAGES"))) {
    const cv::Mat img = cv::imread(p.string(), cv::IMREAD_COLOR);
    batch.push_back(img);
    const auto objects = det.detect(img);
    const auto& expected = cli[p.stem().string()];
    INFO(p.filename().string());
    REQUIRE(objects.size() == expected.size());
    for (size_t i = 0; i < objects.size(); ++i) check_same_object(objects[i], expected[i]);
    // The camera-height head: one height per image, on every object, within (0, h_max].
    for (const auto& obj : objects) {
      REQUIRE(obj.camera_height.has_value());
      CHECK(*obj.camera_height == *objects.front().camera_height);
      CHECK(*obj.camera_height > 0);
      CHECK(*obj.camera_height <= 10);
    }
    n += objects.size();
  }
  CHECK(n > 0);
  // A batch gives each image's objects, as one by one.
  const auto all = det.detect(batch);
  REQUIRE(all.size() == batch.size());
  for (size_t k = 0; k < batch.size(); ++k) {
    const auto one = det.detect(batch[k]);
    REQUIRE(all[k].size() == one.size());
    for (size_t i = 0; i < one.size(); ++i) CHECK(all[k][i].score == one[i].score);
  }
  // The overlay: the image with something drawn on it, the input untouched.
  const cv::Mat before = batch.front().clone();
  const cv::Mat drawn = det.draw(batch.front(), det.detect(batch.front()));
  CHECK(drawn.size() == before.size());
  CHECK(cv::norm(before, batch.front(), cv::NORM_INF) == 0);
  CHECK(cv::norm(drawn, before, cv::NORM_INF) > 0);
}

TEST_CASE("api: Tracker::update gives omnidist track's tracks", "[api]") {
  const ApiFixture f = ApiFixture::open();
  REQUIRE(f.ready());
  const auto cli = omnidist::test::read_json_lines(f.dir / "cli/track/tracks.jsonl");
  omnidist::DetectorOptions o;
  o.conf = std::stod(f.get("CONF"));
  o.precision = f.get("PRECISION");
  omnidist::Detector det(f.get("WEIGHTS"), o);
  const double fps = std::stod(f.get("FPS"));
  omnidist::Tracker tracker(det, {fps, f.track_overrides()});
  const auto frames = sorted_images(f.get("FRAMES"));
  REQUIRE(frames.size() == cli.size());
  size_t rows = 0;
  for (size_t k = 0; k < frames.size(); ++k) {
    const auto tracks = tracker.update(det.detect(cv::imread(frames[k].string(), cv::IMREAD_COLOR)), k / fps);
    INFO("frame " << k);
    CHECK(cli[k].at("frame").get<long>() == long(k) + 1);
    const auto& expected = cli[k].at("tracks");
    REQUIRE(tracks.size() == expected.size());
    for (size_t i = 0; i < tracks.size(); ++i) check_same_track(tracks[i], expected[i]);
    rows += tracks.size();
  }
  CHECK(rows > 0);
  CHECK(tracker.frame() == int(frames.size()));
}

TEST_CASE("api: a time gap passes as empty frames, a repeated time is skipped", "[api]") {
  // Two objects moving right by 2 px a frame, one without a distance.
  auto frame = [](int k) {
    omnidist::Object a, b;
    a.box = {10.f + 2 * k, 10, 30.f + 2 * k, 40}, a.score = 0.9f, a.distance = 5.0f - 0.1f * k;
    b.box = {60.f + 2 * k, 20, 80.f + 2 * k, 60}, b.score = 0.8f, b.cls = 1;
    return std::vector<omnidist::Object>{a, b};
  };
  omnidist::TrackerOptions o;
  o.fps = 10;
  omnidist::Tracker by_time(o), by_frame(o);
  for (int k : {0, 1, 2}) {
    by_time.update(frame(k), k / 10.0);
    by_frame.update(frame(k));
  }
  // Frames 3 and 4 missing: the time jumps to frame 5; stepped by hand, two empty frames.
  const auto jumped = by_time.update(frame(5), 0.5);
  by_frame.update({});
  by_frame.update({});
  const auto stepped = by_frame.update(frame(5));
  CHECK(by_time.frame() == 6);
  CHECK(by_frame.frame() == 6);
  REQUIRE(jumped.size() == 2);
  REQUIRE(stepped.size() == jumped.size());
  for (size_t i = 0; i < jumped.size(); ++i) {
    CHECK(jumped[i].id == stepped[i].id);
    CHECK(jumped[i].box.x1 == stepped[i].box.x1);
    CHECK(jumped[i].distance == stepped[i].distance);
    CHECK(jumped[i].range_rate == stepped[i].range_rate);
  }
  // Track 1 carries the range, approaching (1 m/s); track 2 has none.
  const auto& with = jumped[0].id == 1 ? jumped[0] : jumped[1];
  const auto& without = jumped[0].id == 1 ? jumped[1] : jumped[0];
  REQUIRE(with.distance.has_value());
  CHECK(*with.distance == Approx(4.5).margin(0.2));
  CHECK(with.range_rate < 0);
  CHECK_FALSE(without.distance.has_value());
  CHECK(without.cls == 1);
  // The same time again (a duplicated frame): skipped, no tracks, no step.
  CHECK(by_time.update(frame(5), 0.5).empty());
  CHECK(by_time.update(frame(5), 0.52).empty());  // rounds to the same frame at 10 fps
  CHECK(by_time.frame() == 6);
}

TEST_CASE("api: bad input is an error naming it", "[api]") {
  auto message = [](auto&& f) -> std::string {
    try {
      f();
    } catch (const std::runtime_error& e) {
      return e.what();
    }
    return "no error";
  };
  CHECK_THAT(message([] { omnidist::Detector d("no_such_model.ckpt"); }),
             Catch::Contains("no_such_model.ckpt"));
  const ApiFixture f = ApiFixture::open();
  REQUIRE(f.ready());
  omnidist::DetectorOptions bad;
  bad.overrides = {"detect.cnf=0.5"};
  CHECK_THAT(message([&] { omnidist::Detector d(f.get("WEIGHTS"), bad); }), Catch::Contains("detect.cnf"));
  bad.overrides = {};
  bad.conf = 1.5;
  CHECK_THAT(message([&] { omnidist::Detector d(f.get("WEIGHTS"), bad); }), Catch::Contains("detect.conf"));
  omnidist::Detector det(f.get("WEIGHTS"));
  CHECK_THAT(message([&] { det.detect(cv::Mat(8, 8, CV_8UC1, cv::Scalar(0))); }), Catch::Contains("CV_8UC3"));
  CHECK_THAT(message([&] { det.detect(cv::Mat()); }), Catch::Contains("BGR uint8"));

  omnidist::Tracker t;
  omnidist::Object o;
  o.box = {10, 10, 5, 20};
  CHECK_THAT(message([&] { t.update({o}, 0); }), Catch::Contains("Object.box"));
  o.box = {0, 0, 5, 5};
  o.score = 2;
  CHECK_THAT(message([&] { t.update({o}, 0); }), Catch::Contains("Object.score"));
  CHECK_THAT(message([&] { omnidist::Tracker x({-1, {}}); }), Catch::Contains("fps"));
  CHECK_THAT(message([&] { omnidist::Tracker x({10, {"track.hig_thresh=0.3"}}); }), Catch::Contains("track.hig_thresh"));
  CHECK_THAT(message([&] { omnidist::Tracker x(det, {10, {"track.high_thresh=2"}}); }),
             Catch::Contains("track.high_thresh"));
  // The offline smoother needs the whole sequence: the online Tracker refuses it.
  CHECK_THAT(message([&] { omnidist::Tracker x({10, {"track.smooth=true"}}); }), Catch::Contains("track.smooth"));
}

TEST_CASE("api: an object's distance_sigma weighs its distance in the track's range", "[api]") {
  // The same track, measured at 5 m with sigma 0.1 m for three frames, then
  // at 8 m: with a small sigma for that measurement the filtered range moves
  // nearly all the way, with a large one hardly at all (the Kalman gain).
  auto run = [](float sigma) {
    omnidist::Tracker t({10, {}});
    std::vector<omnidist::Track> last;
    for (int k = 0; k < 4; ++k) {
      omnidist::Object o;
      o.box = {10, 10, 30, 40}, o.score = 0.9f;
      o.distance = k < 3 ? 5.0f : 8.0f;
      o.distance_sigma = k < 3 ? 0.1f : sigma;
      last = t.update({o});
    }
    REQUIRE(last.size() == 1);
    REQUIRE(last[0].distance.has_value());
    REQUIRE(last[0].measured_distance.has_value());
    CHECK(*last[0].measured_distance == 8.0f);
    return *last[0].distance;
  };
  const float confident = run(0.01f), doubtful = run(100.0f);
  CHECK(confident > 7.9f);
  CHECK(doubtful < 5.2f);
}
