// The Exporter: its format table, option checks, and that an exported file
// depends only on the checkpoint's weights and the requested precision, not
// on the inference precision the checkpoint's config asks for.
#include "catch_torch.hpp"

#include <algorithm>
#include <filesystem>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/export/exporter.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/yolo.hpp"
#include "test_support.hpp"

using namespace omnidist;
namespace fs = std::filesystem;

namespace {

// A tiny distance model with non-trivial BatchNorm statistics, saved as a
// checkpoint whose config asks for `precision` at inference.
void write_checkpoint(const fs::path& path, const std::string& precision) {
  torch::manual_seed(11);
  const std::string cfg = std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml";
  model::Yolo net(model::YoloOptions(cfg).nc(2).distance_head(model::DistanceHeadOptions().d_max(20)));
  {
    torch::NoGradGuard ng;
    for (auto& sub : net->modules(true))
      if (auto* bn = sub->as<torch::nn::BatchNorm2dImpl>()) {
        bn->running_mean.uniform_(-0.3, 0.3);
        bn->running_var.uniform_(0.5, 2.0);
        bn->weight.uniform_(0.5, 1.5);
      }
  }
  Config c = Config::defaults({"model.nc=2", "model.d_max=20", "data.imgsz=64", "model.cfg=" + cfg,
                               "precision=" + precision, "train.precision=" + precision});
  model::Checkpoint ck;
  ck.model = model::state_dict(*net);
  ck.config_yaml = c.dump();
  ck.epoch = 0;
  fs::create_directories(path.parent_path());
  model::save_checkpoint(path.string(), ck);
}

}  // namespace

TEST_CASE("export: the file does not inherit the checkpoint's inference precision", "[export][exporter]") {
  const auto root = test::temp_dir("exporter_precision");
  // Same file name in two folders: the metadata names the source file.
  write_checkpoint(root / "fp32" / "w.ckpt", "fp32");
  write_checkpoint(root / "bf16" / "w.ckpt", "bf16");
  write_checkpoint(root / "fp16" / "w.ckpt", "fp16");  // fp16 inference is CUDA-only: loading it must not matter
  for (const std::string prec : {"fp32", "fp16"}) {
    INFO("--precision " << prec);
    exporter::ExportOptions o;
    o.precision = prec;
    const exporter::Exporter ex(o);
    std::string bytes[3];
    int k = 0;
    for (const char* run : {"fp32", "bf16", "fp16"}) {
      const auto out = root / (std::string(run) + "_" + prec + ".onnx");
      ex.run((root / run / "w.ckpt").string(), out.string());
      bytes[k++] = read_file(out.string());
    }
    REQUIRE(!bytes[0].empty());
    CHECK(bytes[1] == bytes[0]);  // bit-identical weights (and graph, and metadata)
    CHECK(bytes[2] == bytes[0]);
  }
}

TEST_CASE("export: the format table and option checks", "[export][exporter]") {
  std::vector<std::string> names;
  for (const auto& f : exporter::Exporter::formats()) names.push_back(f.name);
  CHECK(names == std::vector<std::string>{"onnx", "ckpt"});
  exporter::ExportOptions o;
  o.format = "tflite";
  CHECK_THROWS_WITH(exporter::Exporter(o), Catch::Contains("--format must be one of onnx, ckpt, not 'tflite'"));
  o.format = "onnx";
  o.precision = "bf16";
  CHECK_THROWS_WITH(exporter::Exporter(o), Catch::Contains("--precision must be fp32, fp16 or int8, not 'bf16'"));
  o.format = "ckpt";
  o.precision = "int8";  // int8 is the ONNX file's; a checkpoint takes it from omnidist quantize
  CHECK_THROWS_WITH(exporter::Exporter(o), Catch::Contains("--precision must be fp32 or fp16, not 'int8'"));
  o = {};
  o.format = "ckpt";
  o.with_nms = true;
  CHECK_THROWS_WITH(exporter::Exporter(o), Catch::Contains("are ONNX options"));
  CHECK(exporter::parse_imgsz("640") == std::pair{640, 640});
  CHECK(exporter::parse_imgsz("480,640") == std::pair{480, 640});
  CHECK(exporter::parse_imgsz("480x640") == std::pair{480, 640});
  CHECK_THROWS_WITH(exporter::parse_imgsz("big"), Catch::Contains("'big'"));
  CHECK_THROWS_WITH(exporter::parse_imgsz("0"), Catch::Contains("'0'"));
}

TEST_CASE("export: a format added to the table is listed, checked and run like the built-in ones",
          "[export][exporter]") {
  // docs/architecture.md "How to extend": an export format is a row of the
  // table with its writer. This one writes the checkpoint's tensor names.
  exporter::ExportFormat names_format;
  names_format.name = "names";
  names_format.description = "the checkpoint's tensor names, one a line";
  names_format.precisions = {"fp32"};
  names_format.write = [](const exporter::ExportOptions&, const std::string& weights, const std::string& out) {
    std::string text;
    for (const auto& [name, tensor] : model::load_checkpoint(weights).model) text += name + "\n";
    write_file_atomic(out, text);
    return exporter::ExportResult{out, weights + " → " + out};
  };
  exporter::Exporter::add_format(names_format);
  CHECK(exporter::Exporter::formats().back().name == "names");
  CHECK_THROWS_WITH(exporter::Exporter::add_format(names_format), Catch::Contains("already in the table"));
  exporter::ExportFormat no_writer;
  no_writer.name = "nothing";
  CHECK_THROWS_WITH(exporter::Exporter::add_format(no_writer), Catch::Contains("has no writer"));

  exporter::ExportOptions o;
  o.format = "names";
  o.precision = "fp16";
  CHECK_THROWS_WITH(exporter::Exporter(o), Catch::Contains("--precision must be fp32, not 'fp16'"));
  o.precision = "fp32";
  o.dynamic_batch = true;
  CHECK_THROWS_WITH(exporter::Exporter(o), Catch::Contains("are ONNX options"));
  o.dynamic_batch = false;
  const auto root = test::temp_dir("exporter_added_format");
  write_checkpoint(root / "w.ckpt", "fp32");
  const auto r = exporter::Exporter(o).run((root / "w.ckpt").string(), (root / "w.txt").string());
  CHECK(r.path == (root / "w.txt").string());
  const std::string text = read_file(r.path);
  CHECK(text.find("model.0.conv.weight\n") != std::string::npos);
  CHECK(std::count(text.begin(), text.end(), '\n') == long(model::load_checkpoint((root / "w.ckpt").string()).model.size()));
}
