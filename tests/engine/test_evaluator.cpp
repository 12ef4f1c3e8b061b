// The model-running evaluator, the trainer's validator, predictions scoring
// and the predictor, on a tiny synthetic dataset.
#include "catch_torch.hpp"

#include <fmt/format.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <set>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/letterbox.hpp"
#include "omnidist/data/synth.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/distance_calibration.hpp"
#include "omnidist/engine/evaluate_predictions.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/principal_shift.hpp"
#include "omnidist/engine/predictor.hpp"
#include "omnidist/engine/validator.hpp"
#include "omnidist/eval/predictions.hpp"
#include "omnidist/eval/report.hpp"
#include "engine_test_util.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace omnidist;

namespace {

const std::string& dataset() {
  static const std::string path = omnidist::test::make_synth_dataset("evaluator_ds", "ulm", 30, 64, 5, 1);
  return path;
}

Config config(const fs::path& project, const std::string& name) {
  return Config::defaults({"name=" + name, "project=" + project.string(), "data.dataset=" + dataset(),
                           "data.imgsz=64", "data.workers=1", "eval.batch=2",
                           "model.cfg=" + std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml",
                           "train.batch=4", "train.nbs=4", "train.epochs=1", "train.max_iters=1",
                           "hyp.warmup_epochs=0", "hyp.warmup_min_iters=0", "hyp.mosaic=0"});
}

// The ground truth of a split as a predictions map (score 0.9, exact distance).
eval::PredictionMap perfect_predictions(const data::Dataset& ds) {
  eval::PredictionMap p;
  for (size_t i = 0; i < ds.size(); ++i) {
    auto s = ds.load(i);
    for (const auto& o : s->objects)
      p[s->stem].push_back({o.box.x, o.box.y, o.box.x + o.box.width, o.box.y + o.box.height, 0.9f, o.cls, o.distance});
  }
  return p;
}

}  // namespace

TEST_CASE("Letterbox undone and image shift") {
  data::LetterboxOptions lo;
  lo.target = {64, 64};
  auto info = data::letterbox_geometry({128, 64}, lo);  // scale 0.5, 16 px pad top and bottom
  auto t = torch::tensor({{8.f, 16.f, 40.f, 48.f, 0.8f, 1.f, 12.5f}, {-4.f, 10.f, 70.f, 60.f, 0.3f, 0.f, 3.f}});
  auto d = engine::detections_from_nms(t, info, model::AnchorLayout::of(2, true));
  REQUIRE(d.size() == 2);
  CHECK(d[0].x1 == Approx(16));
  CHECK(d[0].y1 == Approx(0));
  CHECK(d[0].x2 == Approx(80));
  CHECK(d[0].y2 == Approx(64));
  CHECK(d[0].cls == 1);
  CHECK(d[0].distance == Approx(12.5));
  CHECK(d[1].x1 == 0);     // clipped to the original image
  CHECK(d[1].x2 == 128);
  CHECK(d[1].y2 == 64);

  auto img = torch::arange(8, torch::kFloat32).reshape({1, 1, 1, 8});
  auto s2 = engine::shift_images_x(img, 2);
  CHECK(s2[0][0][0][2].item<float>() == 0);
  CHECK(s2[0][0][0][7].item<float>() == 5);
  CHECK(s2[0][0][0][0].item<float>() == Approx(114.0 / 255));
  auto sh = engine::shift_images_x(img, 1.5);
  CHECK(sh[0][0][0][4].item<float>() == Approx(2.5));
  CHECK(engine::shift_images_x(img, -1)[0][0][0][0].item<float>() == 1);
}

TEST_CASE("Predictions scoring: the ground truth scores perfectly and geometric distances on the same boxes") {
  auto ds = data::Dataset::open(dataset(), "val");
  REQUIRE(ds.size() >= 2);
  auto cfg = Config::defaults({"eval.group_by=condition"});
  auto eo = engine::EvalOptions::from_config(cfg);
  eo.progress = false;
  auto preds = perfect_predictions(ds);
  auto r = engine::evaluate_predictions(ds, preds, eo, nullptr);
  REQUIRE(r.overall.n_gt > 0);
  CHECK(r.overall.map50 == Approx(1));
  CHECK(r.overall.map50_95 == Approx(1));
  CHECK(r.overall.distance.abs_err == Approx(0).margin(1e-4));
  CHECK(r.overall.distance.n_matched == r.overall.n_gt_distance);
  CHECK(r.groups.count("moving") == 1);
  REQUIRE(r.overall.per_bin.size() == 3);  // the ulm preset: the paper's 0-4-8-12 m
  CHECK(r.overall.per_bin[2].label == "8-12");

  auto geo = eval::make_distance_estimator(eval::DistanceSource::kGeometric, {cfg, ds, ds.config().d_max});
  auto rg = engine::evaluate_predictions(ds, preds, eo, geo.get());
  CHECK(rg.overall.map50 == Approx(1));
  CHECK(rg.overall.distance.abs_err > 0);
  CHECK(std::isfinite(rg.overall.distance.abs_err));
  CHECK_THROWS_WITH(eval::parse_distance_source("sonar"), Catch::Contains("eval.distance"));
  CHECK(eval::parse_distance_source("depth-model") == eval::DistanceSource::kDepthModel);
  for (const auto& e : eval::distance_sources()) CHECK(eval::parse_distance_source(eval::to_string(e.source)) == e.source);
  CHECK_THROWS_WITH(engine::EvalOptions::from_config(Config::defaults({"eval.group_by=height"})),
                    Catch::Contains("eval.group_by"));
}

TEST_CASE("Evaluator and Predictor take the config's ranges from a config and from a struct filled in code") {
  const model::Yolo none{nullptr};  // the options are checked before the model is used
  // Config::defaults checks the table; a config changed by apply_override reaches the options unchecked.
  auto evaluator_from = [&](const std::string& ov) {
    Config c = Config::defaults();
    c.apply_override(ov);
    engine::Evaluator ev(none, engine::EvalOptions::from_config(c));
  };
  // The boundaries where the evaluator's own checks and the table once disagreed: one answer on both paths.
  for (const std::string ov : {"eval.match_iou=0", "eval.iou=0", "eval.iou=1", "eval.conf=0"}) {
    INFO(ov);
    CHECK_NOTHROW(Config::defaults({ov}));
    CHECK_NOTHROW(evaluator_from(ov));
  }
  for (const std::string key : {"eval.match_iou", "eval.conf"}) {
    INFO(key);
    const std::string msg = "config key '" + key + "': must be a number in [0, 1), got 1";
    CHECK_THROWS_WITH(Config::defaults({key + "=1"}), msg);
    CHECK_THROWS_WITH(evaluator_from(key + "=1"), msg);
  }
  engine::EvalOptions eo;
  eo.max_det = 0;
  CHECK_THROWS_WITH(engine::Evaluator(none, eo), "config key 'eval.max_det': must be a whole number >= 1, got 0");
  eo = {};
  eo.match_iou = 1;
  CHECK_THROWS_WITH(engine::Evaluator(none, eo), Catch::Contains("'eval.match_iou'"));
  auto ds = data::Dataset::open(dataset(), "val");
  CHECK_THROWS_WITH(engine::evaluate_predictions(ds, {}, eo, nullptr), Catch::Contains("'eval.match_iou'"));

  engine::DecodedBackend b;
  b.forward = [](const torch::Tensor&) { return torch::zeros({1, 0, 7}); };
  b.layout = model::AnchorLayout::of(1, true);
  auto predictor_from = [&](const std::string& ov) {
    Config c = Config::defaults();
    c.apply_override(ov);
    engine::Predictor p(b, engine::PredictOptions::from_config(c), {"a"});
  };
  CHECK_NOTHROW(predictor_from("detect.iou=0"));
  CHECK_NOTHROW(predictor_from("detect.conf=0"));
  CHECK_THROWS_WITH(predictor_from("detect.conf=1"), "config key 'detect.conf': must be a number in [0, 1), got 1");
  engine::PredictOptions po;
  po.iou = 1.5;
  CHECK_THROWS_WITH(engine::Predictor(b, po, {"a"}), "config key 'detect.iou': must be a number in [0, 1], got 1.5");
  po = {};
  po.max_det = 0;
  CHECK_THROWS_WITH(engine::Predictor(b, po, {"a"}), Catch::Contains("'detect.max_det'"));
}

TEST_CASE("Trainer validator, checkpoint evaluation, predictor and detect round trip") {
  const auto project = test::temp_dir("evaluator_runs");
  engine::Trainer t(config(project, "v"));
  t.set_validator(engine::metrics_validator());
  auto s = t.train();
  std::set<std::string> keys;
  for (const auto& kv : t.record().last_val.values) keys.insert(kv.first);
  for (const char* k : {"val/total", "metrics/precision", "metrics/recall", "metrics/map50", "metrics/map50_95",
                        "metrics/abs_err", "metrics/w_err"})
    CHECK(keys.count(k) == 1);
  CHECK(std::isfinite(t.record().last_val.fitness));
  CHECK(t.record().last_val.fitness >= 0);

  const std::string ckpt = s.last_ckpt;
  REQUIRE(fs::exists(ckpt));
  auto lm = engine::load_model_checkpoint(ckpt, torch::kCPU, /*fuse=*/true);
  CHECK(lm.nc == 2);
  // The saved config with the overrides takes the table's ranges, as a config file does.
  CHECK_THROWS_WITH(engine::load_model_checkpoint(ckpt, torch::kCPU, false, {"eval.match_iou=1"}),
                    "config key 'eval.match_iou': must be a number in [0, 1), got 1");
  const auto lm0 = engine::load_model_checkpoint(ckpt, torch::kCPU, false, {"eval.match_iou=0"});
  CHECK(lm0.cfg.get<double>("eval.match_iou") == 0);
  auto ds = data::Dataset::open(dataset(), "val");
  auto eo = engine::EvalOptions::from_config(lm.cfg);
  eo.progress = false;
  engine::Evaluator ev(lm.model, eo);
  auto r = ev.run(ds, nullptr);
  CHECK(r.overall.n_images == static_cast<long>(ds.size()));
  CHECK(r.overall.n_gt > 0);
  eo.shift_pp = 5;
  auto rs = engine::Evaluator(lm.model, eo).run(ds, nullptr);
  CHECK(rs.overall.n_images == r.overall.n_images);
  auto settings = engine::settings_json(eo);
  const auto path = eval::write_report((project / "eval").string(), rs, settings, false);
  CHECK(read_json_file(path).at("settings").at("shift_pp").get<double>() == 5);

  // Predictor + detect on the split's image folder; its JSON lines score like any predictions file.
  engine::PredictOptions po;
  po.conf = 0.001;
  po.imgsz = 64;
  engine::Predictor p(lm.model, po, ds.config().names);
  auto sum = engine::detect_source(p, fs::path(ds.ref(0).image).parent_path().string(), (project / "detect").string(),
                                   true, false);
  CHECK(sum.frames == static_cast<long>(ds.size()));
  CHECK(fs::exists(project / "detect" / (ds.ref(0).stem + ".jpg")));
  std::set<std::string> stems;
  for (const auto& ref : ds.refs()) stems.insert(ref.stem);
  auto preds = eval::read_predictions(sum.jsonl, stems, 2);
  long n = 0;
  for (auto& kv : preds) n += static_cast<long>(kv.second.size());
  CHECK(n == sum.detections);
  auto one = p.predict(cv::imread(ds.ref(0).image));
  CHECK(one.size() == preds[ds.ref(0).stem].size());
  // Each line names its class too.
  {
    std::ifstream f(sum.jsonl);
    std::string line;
    REQUIRE(std::getline(f, line));
    const auto j = parse_json(line, sum.jsonl);
    CHECK(j.at("name").get<std::string>() == ds.config().names.at(j.at("class").get<int>()));
    CHECK_FALSE(j.contains("frame"));
  }
  // The default output folder is numbered like run folders: a second detect never mixes with the first.
  const std::string weights_at = (project / "w" / "best.ckpt").string();
  fs::create_directories(project / "w");
  CHECK(engine::default_detect_dir(weights_at) == (project / "w" / "detect").string());
  test::write_text(project / "w" / "detect" / "detections.jsonl", "");
  CHECK(engine::default_detect_dir(weights_at) == (project / "w" / "detect2").string());
  // A folder whose images are all undecodable is an error, not an empty result.
  test::write_text(project / "junk" / "a.png", "not an image\n");
  CHECK_THROWS_WITH(engine::detect_source(p, (project / "junk").string(), (project / "junk_out").string(), false, false),
                    Catch::Contains("none of its 1 image(s) could be decoded"));
  CHECK_THROWS_AS(engine::detect_source(p, (project / "nothing.mp4").string(), (project / "d2").string(), true, false),
                  InputError);

  // A video: frame keys <stem>_<frame>, an overlay video next to the JSON lines.
  const std::string video = (project / "clip.avi").string();
  cv::VideoWriter w(video, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 5, {64, 64});
  if (!w.isOpened()) {
    OD_SKIP_MISSING("no MJPG video writer in this OpenCV build: video source not tested");
  }
  for (size_t i = 0; i < ds.size(); ++i) w.write(cv::imread(ds.ref(i).image));
  w.release();
  cv::VideoCapture probe(video);
  cv::Mat f;
  if (!probe.isOpened() || !probe.read(f)) {
    OD_SKIP_MISSING("no video reader for " << video << " in this OpenCV build: video source not tested");
  }
  auto vs = engine::detect_source(p, video, (project / "video").string(), false, false);
  CHECK(vs.frames == static_cast<long>(ds.size()));
  auto vp = eval::read_predictions(vs.jsonl, {}, 2);
  for (auto& kv : vp) CHECK(kv.first.rfind("clip_00000", 0) == 0);
  CHECK(vs.warnings.empty());

  // The same video cut short (a copy that stopped at 80 %): the frames that
  // remain are detected, and the summary says how many of the announced ones.
  const std::string cut = (project / "cut.avi").string();
  {
    std::ifstream in(video, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, bytes.size() * 4 / 5);
  }
  cv::VideoCapture cp(cut);
  const auto announced = cp.isOpened() ? static_cast<long>(cp.get(cv::CAP_PROP_FRAME_COUNT)) : 0;
  if (announced != static_cast<long>(ds.size())) {
    OD_SKIP_MISSING("this OpenCV build reports " << announced << " frames for a truncated AVI: not testable");
  }
  auto cs = engine::detect_source(p, cut, (project / "cut").string(), false, false);
  CHECK(cs.frames > 0);
  CHECK(cs.frames < announced);
  REQUIRE(cs.warnings.size() == 1);
  CHECK_THAT(cs.warnings[0], Catch::Contains("cut.avi") && Catch::Contains("truncated"));
  // Nothing decodable at all is an error naming the file.
  const std::string husk = (project / "husk.avi").string();
  {
    std::ifstream in(video, std::ios::binary);
    std::string bytes((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(husk, std::ios::binary) << bytes.substr(0, 600);
  }
  if (cv::VideoCapture(husk).isOpened())
    CHECK_THROWS_WITH(engine::detect_source(p, husk, (project / "husk").string(), false, false),
                      Catch::Contains("husk.avi"));
}

namespace {
// A Predictor on one decoded row of a 1-class model with the scale head: a
// 40×40 box at the centre of a 64×64 input, obj 0.9, class 1, distance 6 m,
// b = 0.02 (normalised; d_max 12 linear → 0.24 m).
engine::Predictor one_row_predictor() {
  engine::DecodedBackend b;
  b.layout = model::AnchorLayout::of(1, true, model::DistanceUncertainty::kLaplace);
  b.width = b.height = 64;
  b.forward = [](const torch::Tensor&) { return torch::tensor({32.f, 32.f, 40.f, 40.f, 0.9f, 1.f, 6.f, 0.02f}).view({1, 1, 8}); };
  engine::PredictOptions po;
  po.imgsz = 64;
  return engine::Predictor(b, po, {"person"});
}
}  // namespace

TEST_CASE("Predictor: calibrated distance intervals on detections, labels and JSON", "[interval]") {
  auto p = one_row_predictor();
  eval::IntervalCalibration cal;
  cal.coding = {12.0, false};
  cal.n = 100;
  cal.levels = eval::IntervalCalibration::table_levels();
  cal.quantiles.assign(cal.levels.size(), 2.5);  // q = 2.5 at every level: ± 2.5·0.24 = ± 0.6 m
  cal.constant_quantiles.assign(cal.levels.size(), 0.05);
  cal.constant_scale = 0.02;
  const cv::Mat img(64, 64, CV_8UC3, cv::Scalar(90, 90, 90));
  CHECK_FALSE(p.predict(img).at(0).has_interval());  // not calibrated: no interval
  p.set_calibration(cal, 0.9);
  const auto dets = p.predict(img);
  REQUIRE(dets.size() == 1);
  CHECK(dets[0].distance == Approx(6.0));
  CHECK(dets[0].distance_scale == Approx(0.02));
  CHECK(dets[0].distance_lo == Approx(5.4));
  CHECK(dets[0].distance_hi == Approx(6.6));
  // The same q at 68.27 %: a Laplace of scale 2.5·b/ln(1/0.3173), whose σ is √2 times that.
  CHECK(dets[0].distance_sigma == Approx(0.6 * std::sqrt(2.0) / std::log(1.0 / 0.3173)));
  CHECK(p.label(dets[0]) == "person 0.90 6.0 +/- 0.6 m");  // one ASCII spelling of ±, terminal and overlay
  const Json j = parse_json(eval::format_prediction("img", dets[0]));
  CHECK(j.at("distance_scale").get<double>() == Approx(0.02));
  CHECK(j.at("distance_interval")[0].get<double>() == Approx(5.4));
  CHECK(j.at("distance_interval")[1].get<double>() == Approx(6.6));
  CHECK_FALSE(p.draw(img, dets).empty());
  CHECK_THROWS_WITH(p.set_calibration(cal, 1.0), Catch::Contains("eval.interval_level"));
  // A table-only calibration cannot give a level between its entries: refused, naming the key.
  CHECK_THROWS_WITH(p.set_calibration(cal, 0.905), Catch::Contains("eval.interval_level"));
}

// 7 matched pairs at 5..11 m, errors −0.3..+0.3 m, one scale: too few for a 90 % interval.
static std::vector<omnidist::eval::MatchedPair> seven_calibration_pairs() {
  std::vector<omnidist::eval::MatchedPair> pairs;
  for (int i = 0; i < 7; ++i) {
    omnidist::eval::MatchedPair m;
    m.d = 5.0 + i, m.d_hat = m.d + 0.1 * (i - 3), m.scale = 0.02;
    pairs.push_back(m);
  }
  return pairs;
}

TEST_CASE("Predictor: a calibration too small for the level gives no interval and says uncalibrated", "[interval]") {
  auto p = one_row_predictor();
  // 7 calibration pairs: a 90 % interval needs 9 (⌈8·0.9⌉ = 8 > 7).
  const std::vector<eval::MatchedPair> pairs = seven_calibration_pairs();
  const auto cal = eval::calibrate_intervals(pairs, "laplace", {12.0, false});
  p.set_calibration(cal, 0.9);
  CHECK_FALSE(p.has_intervals());
  const cv::Mat img(64, 64, CV_8UC3, cv::Scalar(90, 90, 90));
  const auto dets = p.predict(img);
  REQUIRE(dets.size() == 1);
  CHECK_FALSE(dets[0].has_interval());  // never [0, 1e9]
  CHECK(p.label(dets[0]) == "person 0.90 6.0 m (uncalibrated)");
  const Json j = parse_json(eval::format_prediction("img", dets[0]));
  CHECK_FALSE(j.contains("distance_interval"));
  // At a level the 7 pairs do give (⌈8·0.5⌉ = 4), the interval is there.
  p.set_calibration(cal, 0.5);
  CHECK(p.has_intervals());
  CHECK(p.predict(img).at(0).has_interval());
}

TEST_CASE("distance calibration: eval.interval_groups picks one quantile table or one per distance bin", "[interval]") {
  CHECK(engine::EvalOptions::from_config(Config::defaults()).interval_groups == "none");
  CHECK_THROWS_WITH(engine::EvalOptions::from_config(Config::defaults({"eval.interval_groups=class"})),
                    Catch::Contains("eval.interval_groups") && Catch::Contains("'class'"));
  eval::MetricsReport r;
  r.options.distance_bins = {0, 4, 8, 12};
  for (int i = 0; i < 60; ++i) {  // 20 pairs per bin, the residual growing with the distance
    eval::MatchedPair p;
    p.d_hat = 2.0 + 4.0 * (i % 3);
    p.d = p.d_hat + 0.05 * (1 + i % 3) * (i % 2 ? 1 : -1);
    p.scale = 0.01;
    r.pairs.push_back(p);
  }
  const eval::DistanceCoding lin{12.0, false};
  auto eo = engine::EvalOptions::from_config(Config::defaults({"eval.interval_groups=distance"}));
  const auto grouped = engine::calibrate_report(r, "laplace", lin, eo);
  CHECK(grouped.group_edges == r.options.distance_bins);
  CHECK(grouped.group_n == std::vector<long>{20, 20, 20});
  // |r|/b = 0.05·k/12/0.01 in bin k: each bin's own quantile.
  for (int k = 0; k < 3; ++k) CHECK(grouped.quantile(0.9, 2.0 + 4.0 * k) == Approx(0.05 * (k + 1) / 0.12));
  eo.interval_groups = "none";
  const auto marginal = engine::calibrate_report(r, "laplace", lin, eo);
  CHECK_FALSE(marginal.grouped());
  CHECK(marginal.quantile(0.9, 2.0) == Approx(0.15 / 0.12));  // the largest score covers 90 % of 60
}

TEST_CASE("eval's interval table: coverage and width per level, uncalibrated where too few pairs", "[interval]") {
  // 7 calibration pairs: 50 % and 80 % are calibrated (⌈8·0.8⌉ = 7), 90 % and 95 % are not.
  const std::vector<eval::MatchedPair> pairs = seven_calibration_pairs();
  const auto cal = eval::calibrate_intervals(pairs, "laplace", {12.0, false});
  const auto m = eval::interval_metrics(pairs, cal, {0, 6, 12}, 0.9);
  const std::string t = engine::interval_table(m);
  INFO(t);
  CHECK(t.find("coverage") != std::string::npos);
  CHECK(t.find("width m") != std::string::npos);
  // The 80 % row: coverage and mean width as computed, to 3 decimals.
  const auto& s80 = m.at_levels.at(1);
  REQUIRE(s80.level == Approx(0.8));
  REQUIRE(s80.calibrated);
  CHECK(t.find(fmt::format("{:>6g}% {:>9.3f} {:>9.3f}", 80.0, s80.coverage, s80.width)) != std::string::npos);
  CHECK(t.find("    90% uncalibrated") != std::string::npos);
  CHECK(t.find("    95% uncalibrated") != std::string::npos);
}
