// Portable runs and exports through the real binary, on a tiny training run
// started from its own folder with relative paths: best.ckpt is the slim
// inference checkpoint and scores like last.ckpt; eval and detect work from
// another folder; export writes ONNX (run back through detect) and slim
// checkpoints; bad inputs and a failed config check are clear errors.
#include "catch_torch.hpp"

#include <sys/wait.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "omnidist/data/dataset.hpp"
#include "omnidist/data/synth.hpp"
#include "omnidist/export/onnx_export.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/checkpoint_slim.hpp"
#include "omnidist/model/int8_conv.hpp"
#include "omnidist/model/quantization.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace omnidist;

namespace {
std::string exe() { return std::string(OMNIDIST_BINARY_DIR) + "/omnidist"; }
// stdout only (the metrics table); `err` adds stderr (the log).
std::pair<int, std::string> run(const std::string& cmd, bool err = true) {
  std::string out;
  FILE* p = ::popen((cmd + (err ? " 2>&1" : " 2>/dev/null")).c_str(), "r");
  REQUIRE(p);
  char buf[4096];
  while (size_t n = std::fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  int s = ::pclose(p);
  return {WIFEXITED(s) ? WEXITSTATUS(s) : 128, out};
}
std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}
long count_lines(const fs::path& p) {
  std::ifstream f(p);
  long n = 0;
  for (std::string l; std::getline(f, l);) n += !l.empty();
  return n;
}
}  // namespace

TEST_CASE("portable runs: slim best.ckpt, eval/detect from another folder, export", "[cli][export]") {
  const auto root = test::temp_dir("cli_export");
  data::SynthOptions so;
  so.preset = "ulm";
  so.n = 24;
  so.imgsz = 64;
  so.seed = 3;
  so.supersample = 1;
  so.out = (root / "work" / "data").string();
  so.progress = false;
  data::generate_synth_dataset(so);

  // Train from root/work with paths relative to it.
  const std::string train = "cd " + (root / "work").string() + " && " + exe() +
                            " train name=r project=runs data.dataset=data/dataset.yaml data.imgsz=64 data.workers=1"
                            " model.cfg=" + std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml"
                            " train.batch=4 train.nbs=4 train.epochs=1 train.max_iters=2 hyp.warmup_epochs=0"
                            " hyp.warmup_min_iters=0 hyp.mosaic=0 eval.batch=4 train.plots=false";
  auto [rc, out] = run(train);
  INFO(out);
  REQUIRE(rc == 0);
  const fs::path run_dir = root / "work" / "runs" / "r";
  const std::string best = (run_dir / "best.ckpt").string(), last = (run_dir / "last.ckpt").string();
  REQUIRE(fs::exists(best));
  REQUIRE(fs::exists(last));

  // Saved paths are absolute.
  CHECK(slurp(run_dir / "config.yaml").find("dataset: " + (root / "work" / "data" / "dataset.yaml").string()) !=
        std::string::npos);

  // best.ckpt: inference-only, with the names; last.ckpt: full state.
  const auto cb = model::load_checkpoint(best), cl = model::load_checkpoint(last);
  CHECK(model::is_inference_checkpoint(cb));
  CHECK(cb.optimizer.empty());
  CHECK(cb.ema.empty());
  CHECK(!cl.optimizer.empty());
  CHECK(!cl.ema.empty());
  CHECK(model::checkpoint_names(cb) == model::checkpoint_names(cl));
  CHECK(!model::checkpoint_names(cb).empty());
  CHECK(fs::file_size(best) * 2 < fs::file_size(last));
  // best's weights are the EMA's of the same (only) epoch.
  for (const auto& [k, t] : cb.model) CHECK(torch::equal(t, cl.ema.at(k)));

  // eval from another folder: the same metrics from best.ckpt and last.ckpt.
  const fs::path elsewhere = root / "elsewhere";
  fs::create_directories(elsewhere);
  const std::string cd = "cd " + elsewhere.string() + " && ";
  auto [rb, eb] = run(cd + exe() + " eval --weights " + best + " --split test --out eb", false);
  auto [rl, el] = run(cd + exe() + " eval --weights " + last + " --split test --out el", false);
  REQUIRE(rb == 0);
  REQUIRE(rl == 0);
  CHECK(eb.find("mAP@.5") != std::string::npos);
  CHECK(eb == el);

  // detect from another folder, names from the checkpoint (no --data).
  const fs::path img_dir = root / "work" / "data" / "images" / "test";
  const std::string one_img = data::list_images(img_dir.string()).at(0);
  auto [rd, od] = run(cd + exe() + " detect --weights " + best + " --source " + img_dir.string() + " --out d_ckpt --conf 0.001");
  INFO(od);
  REQUIRE(rd == 0);
  REQUIRE(fs::exists(elsewhere / "d_ckpt" / "detections.jsonl"));
  const long n_ckpt = count_lines(elsewhere / "d_ckpt" / "detections.jsonl");
  // A video: the overlay video is read back before it is kept; one that comes
  // out unreadable (a full disk) is an error naming it, and nothing is left.
  {
    const std::string clip = (elsewhere / "clip.avi").string();
    cv::VideoWriter w(clip, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 5, {64, 64});
    if (w.isOpened()) {
      for (const auto& f : data::list_images(img_dir.string())) w.write(cv::imread(f));
      w.release();
      auto [rv, ov] = run(cd + exe() + " detect --weights " + best + " --source " + clip + " --out d_video");
      INFO(ov);
      CHECK(rv == 0);
      CHECK(cv::VideoCapture((elsewhere / "d_video" / "clip.mp4").string()).isOpened());
      auto [rf, of] = run(cd + "env OMNIDIST_FAULT=disk_full:clip.mp4 " + exe() + " detect --weights " + best +
                          " --source " + clip + " --out d_full");
      INFO(of);
      CHECK(rf != 0);
      CHECK(of.find("d_full/clip.mp4: the overlay video came out unreadable (disk full?)") != std::string::npos);
      CHECK(fs::is_empty(elsewhere / "d_full"));
    }
  }
  auto [r1, o1] = run(cd + exe() + " detect --weights " + best + " --source " + one_img + " --out d_one --conf 0.001");
  REQUIRE(r1 == 0);
  const auto names = model::checkpoint_names(cb);
  CHECK(std::regex_search(o1, std::regex("(" + names[0] + "|" + names.back() + ") 0\\.[0-9]+ [0-9]+\\.[0-9] m")));

  SECTION("export --format onnx, then detect runs the file through OpenCV DNN") {
    auto [re, oe] = run(cd + exe() + " export --weights " + best + " --format onnx --out m.onnx");
    INFO(oe);
    REQUIRE(re == 0);
    CHECK(oe.find("checker and shape inference passed") != std::string::npos);
    const auto rep = exporter::check_onnx_file((elsewhere / "m.onnx").string());
    CHECK(rep.metadata.at("names") == model::join_names(names));
    CHECK(rep.metadata.at("imgsz") == "64,64");
    auto [rx, ox] = run(cd + exe() + " detect --weights m.onnx --source " + img_dir.string() + " --out d_onnx --conf 0.001");
    INFO(ox);
    REQUIRE(rx == 0);
    // The same detections as the checkpoint (fp32: outputs agree to ~1e-6).
    CHECK(count_lines(elsewhere / "d_onnx" / "detections.jsonl") == n_ckpt);
    auto [rn, on] = run(cd + exe() + " export --weights " + best + " --format onnx --with-nms --dynamic-batch --precision fp16 --imgsz 96 --out n.onnx");
    INFO(on);
    CHECK(rn == 0);
    auto [rz, oz] = run(cd + exe() + " detect --weights n.onnx --source " + one_img + " --out d_nms");
    CHECK(rz != 0);
    CHECK(oz.find("NonMaxSuppression") != std::string::npos);
    // An fp16 file says what to do instead of OpenCV's "Unsupported data type: FLOAT16".
    auto [rh, oh] = run(cd + exe() + " export --weights " + best + " --format onnx --precision fp16 --out h.onnx");
    CHECK(rh == 0);
    auto [rd16, od16] = run(cd + exe() + " detect --weights h.onnx --source " + one_img + " --out d_h");
    CHECK(rd16 != 0);
    CHECK(od16.find("an fp16 ONNX file") != std::string::npos);
    CHECK(od16.find("--precision fp32") != std::string::npos);
  }
  SECTION("export --format ckpt strips a training checkpoint; fp16 halves it") {
    auto [r32, o32] = run(cd + exe() + " export --weights " + last + " --format ckpt --out slim.ckpt");
    REQUIRE(r32 == 0);
    auto [r16, o16] = run(cd + exe() + " export --weights " + last + " --format ckpt --precision fp16 --out slim16.ckpt");
    REQUIRE(r16 == 0);
    CHECK(fs::file_size(elsewhere / "slim.ckpt") < fs::file_size(last) / 2);
    CHECK(fs::file_size(elsewhere / "slim16.ckpt") < fs::file_size(elsewhere / "slim.ckpt") * 6 / 10);
    auto [rs, es] = run(cd + exe() + " eval --weights slim.ckpt --split test --out es", false);
    REQUIRE(rs == 0);
    CHECK(es == eb);
    auto [rh, eh] = run(cd + exe() + " eval --weights slim16.ckpt --split test --out eh", false);
    CHECK(rh == 0);
    CHECK(model::is_inference_checkpoint(model::load_checkpoint((elsewhere / "slim16.ckpt").string())));
  }
  SECTION("int8: eval calibrates on the training split, quantize stores it, detect and the QDQ export use it") {
    if (!model::int8_available()) {  // e.g. a build without oneDNN headers: one line, then fp32
      auto [r0, o0] = run(cd + exe() + " eval --weights " + best + " --split test --precision int8 --out e8");
      CHECK(r0 == 0);
      CHECK(o0.find("int8 requested, but " + model::int8_unavailable_reason() + ": running fp32") != std::string::npos);
      return;  // the fallback is what this build can show (not a skip: the other sections ran)
    }
    auto [r1, o1] = run(cd + exe() + " eval --weights " + best + " --split test --precision int8 --out e8");
    INFO(o1);
    REQUIRE(r1 == 0);
    CHECK(o1.find("int8 calibration: ") != std::string::npos);
    CHECK(slurp(elsewhere / "e8" / "metrics.json").find("\"precision\": \"int8\"") != std::string::npos);
    auto [rq, oq] = run(cd + exe() + " quantize --weights " + best + " --out q.ckpt quant.calib_images=4");
    INFO(oq);
    REQUIRE(rq == 0);
    const auto cq = model::load_checkpoint((elsewhere / "q.ckpt").string());
    const auto cal = model::Int8Calibration::from_json(cq.strings.at(model::kInt8CalibrationKey), "q.ckpt");
    CHECK(cal.images == 4);
    CHECK(!cal.input_scales.empty());
    CHECK(cal.fp32_stem == 1);  // quant.fp32_stem's default
    auto [rq0, oq0] = run(cd + exe() + " quantize --weights " + best + " --out q0.ckpt quant.calib_images=4 quant.fp32_stem=0");
    INFO(oq0);
    REQUIRE(rq0 == 0);
    const auto cal0 = model::Int8Calibration::from_json(
        model::load_checkpoint((elsewhere / "q0.ckpt").string()).strings.at(model::kInt8CalibrationKey), "q0.ckpt");
    CHECK(cal0.fp32_stem == 0);
    CHECK(cal0.input_scales.size() == cal.input_scales.size() + 1);  // layer 0's Conv too
    auto [r2, o2] = run(cd + exe() + " eval --weights q.ckpt --split test --precision int8 --out e8q");
    INFO(o2);
    REQUIRE(r2 == 0);
    CHECK(o2.find("the calibration stored in q.ckpt") != std::string::npos);
    auto [rd8, od8] = run(cd + exe() + " detect --weights q.ckpt --precision int8 --source " + one_img + " --out d8 --conf 0.001");
    INFO(od8);
    CHECK(rd8 == 0);
    auto [rx, ox] = run(cd + exe() + " export --weights q.ckpt --format onnx --precision int8 --out q8.onnx");
    INFO(ox);
    REQUIRE(rx == 0);
    const auto rep = exporter::check_onnx_file((elsewhere / "q8.onnx").string());
    CHECK(rep.metadata.at("precision") == "int8");
    CHECK(rep.op_counts.at("QuantizeLinear") == int(cal.input_scales.size()));
    auto [rdo, odo] = run(cd + exe() + " detect --weights q8.onnx --source " + one_img + " --out d_q8");
    CHECK(rdo != 0);
    CHECK(odo.find("an int8 (QDQ) ONNX file") != std::string::npos);
    CHECK(odo.find("--precision int8") != std::string::npos);
    // Without a calibration the QDQ export says what to run first.
    auto [rn, on] = run(cd + exe() + " export --weights " + best + " --format onnx --precision int8 --out n8.onnx");
    CHECK(rn != 0);
    CHECK(on.find("omnidist quantize") != std::string::npos);
    // A CPU without int8 kernels (simulated): one line, and fp32.
    auto [rf, of] = run(cd + "env OMNIDIST_INT8=0 " + exe() + " eval --weights q.ckpt --split test --precision int8 --out ef");
    INFO(of);
    CHECK(rf == 0);
    CHECK(of.find("int8 requested, but int8 is switched off (OMNIDIST_INT8=0): running fp32") != std::string::npos);
    CHECK(slurp(elsewhere / "ef" / "metrics.json").find("\"precision\": \"fp32\"") != std::string::npos);
    // int8 is for inference: training refuses it by key.
    auto [rt, ot] = run(train + " name=r8 train.precision=int8");
    CHECK(rt != 0);
    CHECK(ot.find("train.precision") != std::string::npos);
    CHECK(ot.find("int8 is an inference precision") != std::string::npos);
  }
  SECTION("bad inputs are clear errors") {
    test::write_text(elsewhere / "dict.pt", "not a checkpoint");
    auto [rb1, ob1] = run(cd + exe() + " export --weights dict.pt --format onnx --out x.onnx");
    CHECK(rb1 != 0);
    CHECK(ob1.find("dict.pt") != std::string::npos);
    auto [rb2, ob2] = run(cd + exe() + " export --weights " + best + " --format tflite --out x.tflite");
    CHECK(rb2 != 0);
    CHECK(ob2.find("--format must be one of onnx, ckpt, not 'tflite'") != std::string::npos);
    auto [rb3, ob3] = run(cd + exe() + " export --weights " + best + " --imgsz 70 --out x.onnx");
    CHECK(rb3 != 0);
    CHECK(ob3.find("multiple of 32") != std::string::npos);
    CHECK(!fs::exists(elsewhere / "x.onnx"));
  }
}

TEST_CASE("a run that fails its config check leaves no run folder and --version", "[cli][export]") {
  const auto root = test::temp_dir("cli_failrun");
  auto [rc, out] = run("cd " + root.string() + " && " + exe() + " train name=bad project=runs data.dataset=missing/dataset.yaml");
  CHECK(rc != 0);
  CHECK(out.find("missing/dataset.yaml") != std::string::npos);
  CHECK(!fs::exists(root / "runs" / "bad"));
  auto [rv, ov] = run(exe() + " --version");
  CHECK(rv == 0);
  CHECK(std::regex_search(ov, std::regex(R"(omnidist [0-9]+\.[0-9]+\.[0-9]+ \(LibTorch [0-9.]+, OpenCV [0-9.]+\))")));
}
