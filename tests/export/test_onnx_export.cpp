// The exported ONNX graph against independent truth: ONNX's own checker and
// shape inference, and OpenCV's DNN module running the file, compared with
// the native (unfused) LibTorch forward's decoded output.
#include "catch_torch.hpp"

#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "omnidist/core/error.hpp"
#include "omnidist/export/onnx_export.hpp"
#include "omnidist/export/onnx_runner.hpp"
#include "omnidist/model/int8_model.hpp"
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
      model::Yolo net(model::YoloOptions(cfg(c.cfg)).nc(3).distance(c.distance).camera_height(c.height).distance_head(
          model::DistanceHeadOptions()
              .norm(model::parse_distance_norm(c.dist_norm))
              .d_max(80)
              .uncertainty(model::parse_distance_uncertainty(c.uncertainty))));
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
  model::Yolo hybrid(model::YoloOptions(cfg("yolov7-tiny.yaml")).nc(1).distance_head(
      model::DistanceHeadOptions().kind(model::DistanceHeadKind::kGeometricPrior)));
  hybrid->eval();
  exporter::OnnxExportOptions ho;
  CHECK_THROWS_WITH(exporter::export_onnx(*hybrid, ho), Catch::Contains("geometric_prior"));
}

TEST_CASE("ONNX export: the int8 QDQ graph passes checker and shape inference", "[export][onnx][int8]") {
  model::Yolo net(model::YoloOptions(cfg("yolov7-tiny.yaml")).nc(2));
  randomize(*net);
  net->eval();
  net->fuse();
  std::map<std::string, float> scales;
  for (const auto& s : model::int8_sites(*net, 2)) scales[s.name] = 0.02f;
  exporter::OnnxExportOptions o;
  o.imgsz_h = o.imgsz_w = 64;
  o.int8_input_scales = scales;
  CHECK_THROWS_WITH(exporter::export_onnx(*net, o), Catch::Contains("opset >= 13"));
  o.opset = 13;
  const auto rep = exporter::check_onnx(exporter::export_onnx(*net, o));
  CHECK(rep.opset == 13);
  CHECK(rep.metadata.at("precision") == "int8");
  for (const char* op : {"QuantizeLinear", "DequantizeLinear", "Conv"})
    CHECK(std::count(rep.op_types.begin(), rep.op_types.end(), op) == 1);
  // One QuantizeLinear per int8 convolution, a DequantizeLinear for its input and its weights.
  CHECK(rep.op_counts.at("QuantizeLinear") == int(scales.size()));
  CHECK(rep.op_counts.at("DequantizeLinear") == 2 * int(scales.size()));
  // The file holds the calibration's input scales and the weights' codes:
  // round half to even of w / (max|w| / 127) per output channel.
  const auto inits = exporter::onnx_initializers(exporter::export_onnx(*net, o));
  int checked = 0;
  for (const auto& s : model::int8_sites(*net, 2)) {
    // The Conv node of a Conv module is "<module>.conv", of a RepConv "<module>.rbr_reparam".
    for (const char* suffix : {".conv", ".rbr_reparam"}) {
      auto it = inits.find(s.name + suffix + ".input_scale");
      if (it == inits.end()) continue;
      INFO(s.name << suffix);
      CHECK(it->second.item<float>() == 0.02f);
      const auto w = s.conv->weight.detach();
      const auto ws = w.abs().amax({1, 2, 3}) / 127;
      CHECK(torch::allclose(inits.at(s.name + suffix + ".weight_scale"), ws));
      const auto codes = (w / ws.reshape({-1, 1, 1, 1})).round().to(torch::kChar);
      CHECK(torch::equal(inits.at(s.name + suffix + ".weight_int8"), codes));
      CHECK(torch::equal(inits.at(s.name + suffix + ".bias"), s.conv->bias.detach()));
      ++checked;
    }
  }
  CHECK(checked == int(scales.size()));
  // Weights as int8 initializers: about a quarter of the float file.
  o.int8_input_scales.clear();
  o.opset = 12;
  const auto f32_size = exporter::export_onnx(*net, o).size();
  o.int8_input_scales = scales;
  o.opset = 13;
  CHECK(exporter::export_onnx(*net, o).size() < f32_size / 2);
  // A scale for a convolution the model lacks; int8 with fp16.
  o.int8_input_scales["model.999"] = 0.1f;
  CHECK_THROWS_WITH(exporter::export_onnx(*net, o), Catch::Contains("model.999"));
  o.int8_input_scales = scales;
  o.fp16 = true;
  CHECK_THROWS_WITH(exporter::export_onnx(*net, o), Catch::Contains("fp16"));
}
