// The exported ONNX graph run by ONNX Runtime (PyPI `onnxruntime`, through
// tests/clients/ort_run.py), against the native forward: the fp32 file to
// 1e-4 relative, the fp16 file within 2e-2, and the in-graph NMS of a
// --with-nms file against the project's own NMS on the same rows.
#include "catch_torch.hpp"

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <tuple>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/eval/nms.hpp"
#include "omnidist/export/onnx_export.hpp"
#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo.hpp"
#include "export_test_util.hpp"
#include "python_clients.hpp"
#include "test_support.hpp"

using namespace omnidist;
namespace fs = std::filesystem;

namespace {

using test::max_rel;
using test::randomize;
std::string cfg(const std::string& name) { return test::model_cfg(name); }

// Every output of `model` on `x`, as ONNX Runtime computes them.
std::map<std::string, torch::Tensor> run_ort(const std::string& py, const fs::path& dir, const std::string& model,
                                             const torch::Tensor& x) {
  const std::string in = (dir / "x.bin").string(), out = (dir / "y").string();
  const auto xc = x.contiguous();
  {
    std::ofstream f(in, std::ios::binary);
    f.write(static_cast<const char*>(xc.data_ptr()), xc.numel() * sizeof(float));
  }
  Json shape = Json::array();
  for (auto s : xc.sizes()) shape.push_back(Json(s));
  write_json_file(in + ".json", Json{{"shape", shape}});
  const std::string cmd = "'" + py + "' '" + test::client_script("ort_run.py") + "' '" + model + "' '" + in + "' '" +
                          out + "' 2>&1";
  REQUIRE(std::system(cmd.c_str()) == 0);
  const Json desc = read_json_file(out + ".json");
  std::map<std::string, torch::Tensor> r;
  for (const auto& [name, d] : desc.at("outputs").items()) {
    std::vector<int64_t> sizes;
    for (const auto& v : d.at("shape")) sizes.push_back(v.get<int64_t>());
    const bool i64 = d.at("dtype").get<std::string>() == "int64";
    const std::string bytes = read_file(out + "." + name + ".bin");
    auto t = torch::empty(sizes, i64 ? torch::kLong : torch::kFloat);
    REQUIRE(bytes.size() == size_t(t.numel()) * t.element_size());
    std::memcpy(t.data_ptr(), bytes.data(), bytes.size());
    r[name] = t;
  }
  return r;
}

}  // namespace

TEST_CASE("ONNX Runtime runs the exported files: fp32 and fp16 against the native forward, in-graph NMS",
          "[export][onnx][onnxruntime]") {
  const std::string py = test::client_python("onnxruntime");
  if (py.empty()) OD_SKIP_MISSING("onnxruntime in .venv-clients (bash scripts/setup_clients.sh)");
  torch::manual_seed(3);
  const fs::path dir = test::temp_dir("onnxruntime");
  model::Yolo net(model::YoloOptions(cfg("yolov7-tiny.yaml")).nc(3).distance(true).camera_height(true).distance_head(
      model::DistanceHeadOptions().d_max(60)));
  randomize(*net);
  net->eval();
  const int size = 96;
  const auto x = torch::rand({1, 3, size, size});
  torch::Tensor ref, ref_h;
  {
    torch::NoGradGuard ng;
    auto o = net->forward(x);
    ref = o.decoded;
    ref_h = o.height_m;
  }
  exporter::OnnxExportOptions o;
  o.imgsz_h = o.imgsz_w = size;
  o.metadata["names"] = "a\nb\nc";

  SECTION("fp32: equal to the native forward to 1e-4 relative") {
    const std::string path = (dir / "m32.onnx").string();
    exporter::write_onnx(path, *net, o);
    auto y = run_ort(py, dir, path, x);
    REQUIRE(y.at("detections").sizes() == ref.sizes());
    const double rel = max_rel(y.at("detections"), ref);
    INFO("max relative difference " << rel);
    CHECK(rel < 1e-4);
    CHECK(max_rel(y.at("camera_height"), ref_h) < 1e-4);
  }
  SECTION("fp16: within 2e-2 of the native forward") {
    o.fp16 = true;
    const std::string path = (dir / "m16.onnx").string();
    exporter::write_onnx(path, *net, o);
    auto y = run_ort(py, dir, path, x);
    REQUIRE(y.at("detections").sizes() == ref.sizes());
    CHECK(y.at("detections").scalar_type() == torch::kFloat);  // the interface stays float32
    // Boxes are pixels (up to ~100), scores [0, 1], distances metres: relative
    // to each value, with a floor of 1 so that tiny scores compare absolutely.
    const double rel = max_rel(y.at("detections"), ref, 1.0);
    INFO("max difference relative to max(|x|, 1): " << rel);
    CHECK(rel < 2e-2);
    CHECK(max_rel(y.at("camera_height"), ref_h, 1.0) < 2e-2);
  }
  SECTION("--with-nms: the graph's NonMaxSuppression keeps the rows our NMS keeps") {
    o.with_nms = true;
    // Random weights score low: a threshold that keeps the best tenth of the
    // (row, class) scores, halfway between two of them so that neither side's
    // rounding of it decides.
    const auto scores = std::get<0>((ref[0].slice(1, 4, 5) * ref[0].slice(1, 5, 8)).flatten().sort(0, true));
    int64_t k = scores.size(0) / 10;
    while (k + 1 < scores.size(0) && scores[k].item<float>() - scores[k + 1].item<float>() < 1e-6f) ++k;
    o.nms_conf = 0.5 * (scores[k].item<double>() + scores[k + 1].item<double>());
    o.nms_iou = 0.45;
    o.nms_max_det = 1000;
    const std::string path = (dir / "nms.onnx").string();
    exporter::write_onnx(path, *net, o);
    auto y = run_ort(py, dir, path, x);
    const auto idx = y.at("nms_indices");
    REQUIRE(idx.dim() == 2);
    REQUIRE(idx.size(1) == 3);
    REQUIRE(idx.size(0) > 0);  // a test that keeps nothing would prove nothing
    // The same rows of `detections` as ours, with the same class each.
    CHECK(torch::allclose(y.at("nms_detections"), y.at("detections")[0].index_select(0, idx.select(1, 2)), 0, 0));
    const auto kept = eval::non_max_suppression(
        ref, 3, eval::NmsOptions().conf_thres(o.nms_conf).iou_thres(o.nms_iou).multi_label(true).max_det(100000))[0];
    // Compare (class, box, score) sets: boxes xyxy from the rows ORT chose.
    std::vector<std::tuple<int, float, float, float, float, float>> theirs, ours;
    const auto det = ref[0];
    for (int64_t k = 0; k < idx.size(0); ++k) {
      const int64_t c = idx[k][1].item<int64_t>(), row = idx[k][2].item<int64_t>();
      const auto r = det[row];
      const float cx = r[0].item<float>(), cy = r[1].item<float>(), w = r[2].item<float>(), h = r[3].item<float>();
      theirs.emplace_back(int(c), cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2,
                          r[4].item<float>() * r[5 + c].item<float>());
    }
    for (int64_t k = 0; k < kept.size(0); ++k) {
      const auto r = kept[k];
      ours.emplace_back(int(r[5].item<float>()), r[0].item<float>(), r[1].item<float>(), r[2].item<float>(),
                        r[3].item<float>(), r[4].item<float>());
    }
    std::sort(theirs.begin(), theirs.end());
    std::sort(ours.begin(), ours.end());
    INFO("ONNX Runtime kept " << theirs.size() << ", ours " << ours.size());
    REQUIRE(theirs.size() == ours.size());
    for (size_t k = 0; k < ours.size(); ++k) {
      CHECK(std::get<0>(theirs[k]) == std::get<0>(ours[k]));
      CHECK(std::get<1>(theirs[k]) == Approx(std::get<1>(ours[k])).margin(1e-3));
      CHECK(std::get<3>(theirs[k]) == Approx(std::get<3>(ours[k])).margin(1e-3));
      CHECK(std::get<5>(theirs[k]) == Approx(std::get<5>(ours[k])).epsilon(1e-4));
    }
  }
}

TEST_CASE("ONNX Runtime runs the int8 QDQ export with the scales of the native int8 path", "[export][onnx][onnxruntime][int8]") {
  const std::string py = test::client_python("onnxruntime");
  if (py.empty()) OD_SKIP_MISSING("onnxruntime in .venv-clients (bash scripts/setup_clients.sh)");
  torch::manual_seed(4);
  const fs::path dir = test::temp_dir("onnxruntime_int8");
  model::Yolo net(model::YoloOptions(cfg("yolov7-tiny.yaml")).nc(2).distance(true).distance_head(
      model::DistanceHeadOptions().d_max(40)));
  randomize(*net);
  net->eval();
  net->fuse();
  model::compat::module_to_channels_last(*net);
  const int size = 96;
  const auto x = torch::rand({1, 3, size, size});
  const auto cal = model::calibrate_int8(*net, {torch::rand({2, 3, size, size}), x}, {model::ClipMethod::kMse, 99.99, 2});
  torch::Tensor fp32, native;
  {
    torch::NoGradGuard ng;
    fp32 = net->forward(model::compat::to_channels_last(x)).decoded;
    model::apply_int8(*net, cal, "test");
    native = net->forward(model::compat::to_channels_last(x)).decoded;
  }
  exporter::OnnxExportOptions o;
  o.imgsz_h = o.imgsz_w = size;
  o.opset = 13;
  o.int8_input_scales = cal.input_scales;
  const std::string path = (dir / "m8.onnx").string();
  exporter::write_onnx(path, *net, o);
  auto y = run_ort(py, dir, path, x).at("detections");
  REQUIRE(y.sizes() == fp32.sizes());
  // ONNX Runtime computes the QDQ graph on the file's int8 codes (the
  // scales and codes themselves: test_onnx_export.cpp). OmniDist's oneDNN
  // path holds the weights at 7 bits on CPUs without VNNI (docs/performance.md
  // "int8"), so the two agree within int8's own error, not exactly.
  const double to_native = max_rel(y, native, 1.0), to_fp32 = max_rel(y, fp32, 1.0);
  INFO("ORT int8 vs native int8 " << to_native << ", vs fp32 " << to_fp32);
  CHECK(to_native < 2e-2);
  CHECK(to_fp32 < 2e-2);
  CHECK(to_fp32 > 0);  // the graph really quantized
  if (model::int8_available()) CHECK(max_rel(native, fp32, 1.0) > 0);
}
