// Depth-model estimator with small TorchScript modules built here.
#include "catch_torch.hpp"

#include <torch/script.h>

#include <filesystem>
#include <yaml-cpp/yaml.h>

#include "omnidist/core/error.hpp"
#include "omnidist/eval/depth_distance.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/depth_anything.hpp"
#include "omnidist/model/weights_import.hpp"
#include "test_support.hpp"

using namespace omnidist;
using namespace omnidist::eval;

namespace {

// A module whose output is `expr` of its input x (normalised RGB, [1, 3, h, w]).
std::string save_module(const std::filesystem::path& dir, const std::string& name, const std::string& expr) {
  torch::jit::Module m(name);
  m.define("def forward(self, x):\n    return " + expr + "\n");
  const auto path = (dir / (name + ".pt")).string();
  m.save(path);
  return path;
}

DepthModelOptions options(const std::string& path, const std::string& output, int n_lowest) {
  DepthModelOptions o;
  o.path = path;
  o.input_w = o.input_h = 32;  // the test images' size: no resampling
  for (int c = 0; c < 3; ++c) o.mean[c] = 0, o.stdev[c] = 1;
  o.output = output;
  o.n_lowest = n_lowest;
  return o;
}

// 32x32 BGR image whose red channel is `r` inside `box` (x, y, w, h) and 250 elsewhere.
cv::Mat image_with(std::vector<std::pair<cv::Rect, int>> regions) {
  cv::Mat img(32, 32, CV_8UC3, cv::Scalar(0, 0, 250));
  for (auto& [rect, r] : regions) img(rect).setTo(cv::Scalar(0, 0, r));
  return img;
}

}  // namespace

TEST_CASE("Depth model (metric): mean of the n lowest depths in the box") {
  const auto dir = test::temp_dir("depth_metric");
  // depth = 100·R/255 metres: R = 51 → 20 m, R = 102 → 40 m, background 98 m.
  const auto path = save_module(dir, "metric", "x[:, 0:1] * 100.0");
  DepthModelDistance est(options(path, "metric", 4), 90);
  // Box [4, 12) x [4, 12): 2 pixels at 20 m, the rest 40 m → n = 4: (2·20 + 2·40)/4 = 30 m.
  cv::Mat img = image_with({{cv::Rect(4, 4, 8, 8), 102}, {cv::Rect(4, 4, 2, 1), 51}});
  std::vector<Detection> d{{4, 4, 12, 12, 0.9f, 0}, {20, 20, 30, 30, 0.5f, 0}};
  est.estimate(img, img.size(), d);
  CHECK(d[0].distance == Approx(30).epsilon(1e-3));
  CHECK(d[1].distance == Approx(90));  // background 98 m, clipped to d_max
  CHECK(est.needs_image());
}

TEST_CASE("Depth model (disparity): scale and shift fitted by least squares") {
  const auto dir = test::temp_dir("depth_disp");
  // disparity = 10·R/255; ground truth obeys 1/d = 0.5·disp + 0.05 exactly.
  const auto path = save_module(dir, "disp", "x[:, 0] * 10.0");  // [1, h, w] output
  DepthModelDistance est(options(path, "disparity", 1), 300);
  auto inv_d = [](int r) { return 0.5 * (10.0 * r / 255) + 0.05; };
  std::vector<DepthFitSample> fit;
  for (int r : {25, 51, 102, 204}) {
    DepthFitSample s;
    s.image = image_with({{cv::Rect(8, 8, 8, 8), r}});
    s.truths.push_back({0, 8, 8, 16, 16, float(1.0 / inv_d(r))});
    s.truths.push_back({0, 8, 8, 16, 16, -1});  // unknown distance: ignored
    fit.push_back(s);
  }
  CHECK(est.fit(fit) == 4);
  CHECK(est.scale() == Approx(0.5).epsilon(1e-4));
  CHECK(est.shift() == Approx(0.05).epsilon(1e-3));
  cv::Mat img = image_with({{cv::Rect(0, 0, 10, 10), 153}});
  std::vector<Detection> d{{0, 0, 10, 10, 0.9f, 0}};
  est.estimate(img, img.size(), d);
  CHECK(d[0].distance == Approx(1.0 / inv_d(153)).epsilon(1e-3));

  DepthModelDistance bad(options(path, "disparity", 1), 300);
  CHECK_THROWS_WITH(bad.fit(std::vector<DepthFitSample>{fit[0]}), Catch::Contains("at least 2"));
  CHECK_THROWS_WITH(bad.estimate(img, img.size(), d), Catch::Contains("scale/shift"));
}

TEST_CASE("Depth model: a wrong output shape is refused naming the shapes") {
  const auto dir = test::temp_dir("depth_bad");
  const auto path = save_module(dir, "bad", "x * 2.0");  // [1, 3, h, w]
  DepthModelDistance est(options(path, "metric", 1), 50);
  cv::Mat img = image_with({});
  std::vector<Detection> d{{0, 0, 10, 10, 0.9f, 0}};
  CHECK_THROWS_WITH(est.estimate(img, img.size(), d),
                    Catch::Contains("[1, 3, 32, 32]") && Catch::Contains("expected [1, 1, h, w]"));
  const auto tuple = save_module(dir, "tuple", "(x, x)");
  DepthModelDistance est2(options(tuple, "metric", 1), 50);
  CHECK_THROWS_WITH(est2.estimate(img, img.size(), d), Catch::Contains("Tuple"));
  CHECK_THROWS_AS(DepthModelDistance(options((dir / "missing.pt").string(), "metric", 1), 50), InputError);
}

TEST_CASE("Depth model options from YAML") {
  auto n = YAML::Load("{path: m.pt, input_size: [64, 48], output: metric, n_lowest: 5, std: [1, 1, 1]}");
  auto o = DepthModelOptions::from_yaml(n);
  CHECK(o.input_w == 64);
  CHECK(o.input_h == 48);
  CHECK(o.output == "metric");
  CHECK(o.n_lowest == 5);
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{path: m.pt, colour: 1}")),
                    Catch::Contains("eval.depth_model.colour"));
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{path: m.pt, output: relative}")),
                    Catch::Contains("eval.depth_model.output"));
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{}")),
                    Catch::Contains("eval.depth_model") && Catch::Contains("arch + weights") && Catch::Contains("path"));
  // The native model: arch + weights; a scalar input size.
  o = DepthModelOptions::from_yaml(YAML::Load("{arch: vitb, weights: w.pth, input_size: 700, output: metric, max_depth: 80}"));
  CHECK(o.native());
  CHECK(o.arch == "vitb");
  CHECK(o.input_size == 700);
  CHECK(o.max_depth == 80);
  CHECK(DepthModelOptions::from_yaml(YAML::Load("{arch: vits, weights: w.pth}")).input_size == 518);
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{arch: vitz, weights: w.pth}")),
                    Catch::Contains("eval.depth_model.arch"));
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{arch: vits}")), Catch::Contains("eval.depth_model.weights"));
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{arch: vits, weights: w.pth, path: m.pt}")),
                    Catch::Contains("not both"));
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{arch: vits, weights: w.pth, input_size: [64, 48]}")),
                    Catch::Contains("eval.depth_model.input_size"));
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{path: m.pt, input_size: 518}")),
                    Catch::Contains("[width, height]"));
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{arch: vits, weights: w.pth, max_depth: 0}")),
                    Catch::Contains("eval.depth_model.max_depth"));
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{path: m.pt, scale: 1}")),
                    Catch::Contains("both scale and shift"));
}

TEST_CASE("Depth-Anything input size: the official keep-aspect, multiple-of-14 rule") {
  using P = std::pair<int, int>;
  CHECK(depth_anything_input_size(640, 480) == P{686, 518});   // 690.67 → 49·14
  CHECK(depth_anything_input_size(518, 518) == P{518, 518});
  CHECK(depth_anything_input_size(480, 640) == P{518, 686});
  CHECK(depth_anything_input_size(539, 518) == P{532, 518});   // 38.5 patches: half to even → 38
  CHECK(depth_anything_input_size(525, 518) == P{532, 518});   // 37.5 → 38
  CHECK(depth_anything_input_size(100, 50) == P{1036, 518});   // the shorter side reaches input_size
  CHECK(depth_anything_input_size(520, 520, 520) == P{532, 532});  // 37.14 → 37 = 518 < 520: up to 38
  CHECK(depth_anything_input_size(1024, 1024, 1024) == P{1036, 1036});  // 73.14 → 73 = 1022 < 1024: up to 74
}

TEST_CASE("Depth model (native Depth-Anything-V2): the official preprocessing, the map at the image size") {
  const auto dir = test::temp_dir("depth_native");
  // vits with its own (random) initial weights, saved as a state dict.
  model::DepthAnything net(model::DepthAnythingOptions::preset("vits").metric(true).max_depth(50));
  net->eval();
  const std::string weights = (dir / "vits.pth").string();
  model::save_state_dict_file(weights, model::state_dict(*net));
  DepthModelOptions o;
  o.arch = "vits";
  o.weights = weights;
  o.input_size = 28;  // 2 × 2 patches: a fast forward
  o.output = "metric";
  o.max_depth = 50;
  DepthModelDistance est(o, 100);
  // An image already at the network's size: no resampling either way, so the
  // map is the network's output on (RGB/255 − mean)/std, exactly.
  cv::Mat img(28, 28, CV_8UC3);
  cv::randu(img, 0, 255);
  const cv::Mat map = est.predict_map(img);
  REQUIRE(map.size() == img.size());
  auto x = torch::empty({1, 3, 28, 28});
  const double mean[3] = {0.485, 0.456, 0.406}, sd[3] = {0.229, 0.224, 0.225};
  for (int r = 0; r < 28; ++r)
    for (int c = 0; c < 28; ++c)
      for (int k = 0; k < 3; ++k)  // k: RGB; the image is BGR
        x[0][k][r][c] = static_cast<float>((img.at<cv::Vec3b>(r, c)[2 - k] / 255.0 - mean[k]) / sd[k]);
  torch::NoGradGuard ng;
  const auto want = net->forward(x)[0];
  const auto got = torch::from_blob(const_cast<float*>(map.ptr<float>()), {28, 28}, torch::kFloat32);
  CHECK(torch::allclose(got, want, 1e-5, 1e-5));
  // Another size: resized to 686 × 518-like proportions and back; the map
  // still covers the image, metres in (0, max_depth).
  cv::Mat wide(30, 40, CV_8UC3, cv::Scalar(90, 120, 200));
  const cv::Mat m2 = est.predict_map(wide);
  CHECK(m2.size() == wide.size());
  double lo = 0, hi = 0;
  cv::minMaxLoc(m2, &lo, &hi);
  CHECK(lo > 0);
  CHECK(hi < 50);
  // A missing weights file is an input error naming it.
  o.weights = (dir / "none.pth").string();
  CHECK_THROWS_WITH(DepthModelDistance(o, 100), Catch::Contains(o.weights));
}
