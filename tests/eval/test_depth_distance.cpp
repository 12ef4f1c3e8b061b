// Depth-model estimator with small TorchScript modules built here.
#include "catch_torch.hpp"

#include <torch/script.h>

#include <filesystem>
#include <yaml-cpp/yaml.h>

#include "omnidist/core/error.hpp"
#include "omnidist/eval/depth_distance.hpp"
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
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{}")), Catch::Contains("eval.depth_model.path"));
  CHECK_THROWS_WITH(DepthModelOptions::from_yaml(YAML::Load("{path: m.pt, scale: 1}")),
                    Catch::Contains("both scale and shift"));
}
