// The exported ONNX graph against independent truth: ONNX's own checker and
// shape inference, and OpenCV's DNN module running the file, compared with
// the native (unfused) LibTorch forward's decoded output.
#include "catch_torch.hpp"

#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "omnidist/core/error.hpp"
#include "omnidist/export/onnx_export.hpp"
#include "omnidist/export/onnx_runner.hpp"
#include "omnidist/model/yolo.hpp"
#include "export_test_util.hpp"

using namespace omnidist;
namespace fs = std::filesystem;

namespace {

using test::max_rel;
using test::randomize;
std::string cfg(const std::string& name) { return test::model_cfg(name); }

std::string tmp_file(const std::string& name) {
  auto d = fs::temp_directory_path() / ("omnidist_test_export_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return (d / name).string();
}

struct Case {
  std::string cfg;
  bool distance, height;
  std::string dist_norm;
  int imgsz;
  std::string uncertainty = "none";  ///< the distance-scale column
};

}  // namespace

TEST_CASE("ONNX export: OpenCV DNN matches the native decoded forward", "[export][onnx]") {
  torch::manual_seed(0);
  const std::vector<Case> cases = {
      {"yolov7-tiny.yaml", true, false, "linear", 96},
      {"yolov7-tiny.yaml", false, false, "linear", 64},
      {"yolov7-tiny.yaml", true, true, "log", 64},
      {"yolov7.yaml", true, true, "linear", 64},
      {"yolov7.yaml", false, false, "linear", 64},
      {"yolov7-tiny.yaml", true, false, "log", 64, "laplace"},
      {"yolov7-tiny.yaml", true, true, "linear", 64, "gaussian"},
  };
  for (const auto& c : cases) {
    DYNAMIC_SECTION(c.cfg << " distance=" << c.distance << " height=" << c.height << " " << c.dist_norm << " "
                          << c.uncertainty) {
      model::Yolo net(model::YoloOptions(cfg(c.cfg)).nc(3).distance(c.distance).camera_height(c.height)
                          .dist_norm(c.dist_norm).d_max(80).distance_uncertainty(c.uncertainty));
      randomize(*net);
      net->eval();
      exporter::OnnxExportOptions o;
      o.imgsz_h = o.imgsz_w = c.imgsz;
      o.metadata["names"] = "a\nb\nc";
      const std::string path = tmp_file("m.onnx");
      exporter::write_onnx(path, *net, o);

      // The file passes ONNX's checker and strict shape inference.
      const auto rep = exporter::check_onnx_file(path);
      const int64_t A = 3 * (c.imgsz / 8) * (c.imgsz / 8) * (1 + 4 + 16) / 16;
      const int64_t extras = (c.distance ? 1 : 0) + (c.uncertainty != "none" ? 1 : 0);
      REQUIRE(rep.shapes.at("detections") == std::vector<int64_t>{1, A, 5 + 3 + extras});
      REQUIRE(rep.metadata.at("num_extras") == std::to_string(extras));
      REQUIRE(rep.metadata.at("distance_uncertainty") == c.uncertainty);
      if (c.height) REQUIRE(rep.shapes.at("camera_height") == std::vector<int64_t>{1, 1});
      REQUIRE(rep.metadata.at("nc") == "3");
      REQUIRE(rep.metadata.at("names") == "a\nb\nc");
      REQUIRE(rep.metadata.at("dist_norm") == c.dist_norm);
      CHECK(net->fused() == false);  // export fused a copy

      const auto x = torch::rand({1, 3, c.imgsz, c.imgsz});
      torch::Tensor ref, ref_h;
      {
        torch::NoGradGuard ng;
        auto out = net->forward(x);
        ref = out.decoded;
        ref_h = out.height_m;
      }
      exporter::OnnxRunner r(path);
      REQUIRE(r.names() == std::vector<std::string>{"a", "b", "c"});
      REQUIRE(r.layout() == net->layout());  // the runner reads the rows back from the metadata
      auto got = r.forward(x);
      REQUIRE(got.decoded.sizes() == ref.sizes());
      const double rel = max_rel(got.decoded, ref);
      INFO("max relative difference " << rel);
      CHECK(rel < 1e-4);
      if (c.height) {
        REQUIRE(got.height_m.defined());
        CHECK(max_rel(got.height_m, ref_h) < 1e-4);
      }
    }
  }
}

TEST_CASE("ONNX export: options (fp16, dynamic batch, NMS) pass checker and shape inference", "[export][onnx]") {
  torch::manual_seed(1);
  model::Yolo net(model::YoloOptions(cfg("yolov7-tiny.yaml")).nc(2).camera_height(true));
  net->eval();
  exporter::OnnxExportOptions o;
  o.imgsz_h = 64, o.imgsz_w = 96;
  o.dynamic_batch = true;
  o.with_nms = true;
  const auto rep = exporter::check_onnx(exporter::export_onnx(*net, o));
  const int64_t A = 3 * (8 * 12 + 4 * 6 + 2 * 3);
  CHECK(rep.shapes.at("images") == std::vector<int64_t>{-1, 3, 64, 96});
  CHECK(rep.shapes.at("detections") == std::vector<int64_t>{-1, A, 8});
  CHECK(rep.shapes.at("nms_indices") == std::vector<int64_t>{-1, 3});
  CHECK(rep.shapes.at("nms_detections") == std::vector<int64_t>{-1, 8});
  CHECK(rep.metadata.at("with_nms") == "true");
  CHECK(std::count(rep.op_types.begin(), rep.op_types.end(), "NonMaxSuppression") == 1);

  SECTION("fp16 weights: half the size, checker and shape inference pass") {
    exporter::OnnxExportOptions h;
    h.imgsz_h = h.imgsz_w = 64;
    const auto f32 = exporter::export_onnx(*net, h);
    h.fp16 = true;
    const auto f16 = exporter::export_onnx(*net, h);
    const auto r16 = exporter::check_onnx(f16);
    CHECK(r16.metadata.at("precision") == "fp16");
    CHECK(double(f16.size()) < 0.6 * double(f32.size()));
  }
}

TEST_CASE("ONNX export: bad inputs are clear errors", "[export][onnx]") {
  model::Yolo net(model::YoloOptions(cfg("yolov7-tiny.yaml")).nc(1));
  net->eval();
  exporter::OnnxExportOptions o;
  o.imgsz_h = o.imgsz_w = 100;  // not a multiple of 32
  CHECK_THROWS_WITH(exporter::export_onnx(*net, o), Catch::Contains("multiple of 32"));
  CHECK_THROWS_WITH(exporter::check_onnx("not a model"), Catch::Contains("ONNX"));
  // A checkpoint is not an ONNX file.
  const std::string p = tmp_file("bogus.onnx");
  { std::ofstream(p) << "garbage"; }
  CHECK_THROWS_WITH(exporter::OnnxRunner(p), Catch::Contains("bogus.onnx"));
  // The hybrid head's distance needs its lens-table prior, which the graph
  // does not carry: refused by name, never exported with a wrong distance.
  model::Yolo hybrid(model::YoloOptions(cfg("yolov7-tiny.yaml")).nc(1).distance_head("geometric_prior"));
  hybrid->eval();
  exporter::OnnxExportOptions ho;
  CHECK_THROWS_WITH(exporter::export_onnx(*hybrid, ho), Catch::Contains("geometric_prior"));
}
