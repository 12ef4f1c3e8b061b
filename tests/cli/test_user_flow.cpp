// Where features meet, through the real binary on one tiny run: the flags an
// Ultralytics user types, evaluations that never replace one another, detect
// on an ONNX file writing under runs/, the README's commands scoring one
// split, and the set-up script installing per purpose.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "cli_test_util.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/synth.hpp"
#include "omnidist/engine/ablation.hpp"
#include "omnidist/report/paper_tables.hpp"
#include "omnidist/report/results.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace omnidist;

namespace {

std::string exe() { return std::string(OMNIDIST_BINARY_DIR) + "/omnidist"; }
std::string source_dir() { return OMNIDIST_SOURCE_DIR; }

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// One tiny run (1 epoch, 2 steps) on a small synthetic set, made once.
struct TinyRun {
  fs::path root, data, run;
};
const TinyRun& tiny_run() {
  static const TinyRun r = [] {
    TinyRun t;
    t.root = test::temp_dir("cli_user_flow");
    data::SynthOptions so;
    so.preset = "ulm";
    so.n = 16;
    so.imgsz = 64;
    so.seed = 5;
    so.supersample = 1;
    so.out = (t.root / "data").string();
    so.progress = false;
    data::generate_synth_dataset(so);
    t.data = t.root / "data" / "dataset.yaml";
    t.run = t.root / "runs" / "r";
    // --weights-free flags of train: --device and --epochs as shortcuts of their keys.
    const std::string cmd = exe() + " train --device cpu --epochs 1 name=r project=" + (t.root / "runs").string() +
                            " data.dataset=" + t.data.string() + " data.imgsz=64 data.workers=1 model.cfg=" +
                            source_dir() + "/configs/models/yolov7-tiny.yaml train.batch=4 train.nbs=4"
                            " train.max_iters=2 hyp.warmup_epochs=0 hyp.warmup_min_iters=0 hyp.mosaic=0"
                            " eval.batch=4 train.plots=false train.precision=fp32 precision=fp32";
    auto [rc, out] = test::run_capture(cmd);
    INFO(out);
    REQUIRE(rc == 0);
    return t;
  }();
  return r;
}

}  // namespace

TEST_CASE("a flat Ultralytics key names the key to use", "[cli][flow]") {
  auto [rc, out] = test::run_capture(exe() + " train epochs=3");
  CHECK(rc == 1);
  CHECK_THAT(out, Catch::Contains("config key 'epochs'") && Catch::Contains("did you mean train.epochs=3?"));
  auto [rc2, out2] = test::run_capture(exe() + " eval --weights x.ckpt conf=0.3");
  CHECK(rc2 == 1);
  CHECK_THAT(out2, Catch::Contains("eval.conf=0.3") && Catch::Contains("detect.conf=0.3"));
}

TEST_CASE("flag --device, --imgsz, --batch and --weights are shortcuts of their keys", "[cli][flow]") {
  const auto& t = tiny_run();
  const std::string best = (t.run / "best.ckpt").string();
  // eval: --imgsz, --batch, --device; the settings record what ran.
  auto [re, oe] = test::run_capture(exe() + " eval --weights " + best + " --split test --imgsz 64 --batch 2 --device cpu"
                                    " --out " + (t.root / "e_flags").string());
  INFO(oe);
  REQUIRE(re == 0);
  const Json m = read_json_file((t.root / "e_flags" / "metrics.json").string());
  CHECK(m.at("settings").at("batch").get<int>() == 2);
  CHECK(m.at("settings").at("imgsz").get<int>() == 64);
  // detect: --imgsz and --device.
  const std::string img = data::list_images((t.root / "data/images/test").string()).at(0);
  auto [rd, od] = test::run_capture(exe() + " detect --weights " + best + " --source " + img +
                                    " --imgsz 64 --device cpu --out " + (t.root / "d_flags").string());
  INFO(od);
  CHECK(rd == 0);
  CHECK(fs::exists(t.root / "d_flags" / "detections.jsonl"));
  // train: --weights is model.weights (a fine-tune from best.ckpt, recorded in config.yaml).
  auto [rt, ot] = test::run_capture(exe() + " train --weights " + best + " --device cpu --epochs 1 name=ft project=" +
                                    (t.root / "runs").string() + " data.dataset=" + t.data.string() +
                                    " data.imgsz=64 data.workers=1 model.cfg=" + source_dir() +
                                    "/configs/models/yolov7-tiny.yaml train.batch=4 train.nbs=4 train.max_iters=1"
                                    " hyp.warmup_epochs=0 hyp.mosaic=0 eval.batch=4 train.plots=false");
  INFO(ot);
  REQUIRE(rt == 0);
  CHECK(slurp(t.root / "runs" / "ft" / "config.yaml").find("weights: " + best) != std::string::npos);
}

TEST_CASE("a second eval, or one at another precision, never replaces the first", "[cli][flow]") {
  const auto& t = tiny_run();
  const std::string best = (t.run / "best.ckpt").string();
  auto [r1, o1] = test::run_capture(exe() + " eval --weights " + best + " --split test");
  INFO(o1);
  REQUIRE(r1 == 0);
  // The default folder names the precision `auto` ran, unless fp32 (bf16 on
  // a CPU with native bf16): read it from the file the run wrote.
  fs::path folder = t.run / "eval_test_learned";
  if (!fs::exists(folder / "metrics.json")) folder = t.run / "eval_test_learned_bf16";
  REQUIRE(fs::exists(folder / "metrics.json"));
  const std::string ran = read_json_file((folder / "metrics.json").string())["settings"]["precision"].get<std::string>();
  CHECK(folder.filename().string() == (ran == "fp32" ? "eval_test_learned" : "eval_test_learned_" + ran));
  const std::string first = slurp(folder / "metrics.json");
  auto [r2, o2] = test::run_capture(exe() + " eval --weights " + best + " --split test");
  INFO(o2);
  REQUIRE(r2 == 0);
  const std::string second = folder.filename().string() + "2";
  CHECK(fs::exists(t.run / second / "metrics.json"));  // numbered, as detect's folders
  CHECK(o2.find(second + "/metrics.json") != std::string::npos);
  CHECK(slurp(folder / "metrics.json") == first);
  // The precision is in the name (int8 after quantize, the README's flow), where oneDNN runs here.
  auto [rq, oq] = test::run_capture(exe() + " quantize --weights " + best + " --split val");
  if (rq == 0) {
    auto [r3, o3] = test::run_capture(exe() + " eval --weights " + best + " --split test --precision int8");
    INFO(o3);
    REQUIRE(r3 == 0);
    CHECK(fs::exists(t.run / "eval_test_learned_int8" / "metrics.json"));
    CHECK(slurp(folder / "metrics.json") == first);
  } else {
    WARN("quantize did not run here (" << oq.substr(0, 200) << "): the int8 folder name is not checked");
  }
  // An explicit --out that holds an evaluation is replaced, and the log says so.
  auto [r4, o4] = test::run_capture(exe() + " eval --weights " + best + " --split test --out " + folder.string());
  REQUIRE(r4 == 0);
  CHECK(o4.find("replacing the evaluation in") != std::string::npos);
}

TEST_CASE("detect with an ONNX file outside a run folder writes under runs/detect/", "[cli][flow]") {
  const auto& t = tiny_run();
  const fs::path here = t.root / "onnx_here";
  fs::create_directories(here);
  const std::string onnx = (here / "tiny.onnx").string();
  auto [rx, ox] = test::run_capture(exe() + " export --weights " + (t.run / "best.ckpt").string() +
                                    " --format onnx --imgsz 64 --out " + onnx);
  INFO(ox);
  REQUIRE(rx == 0);
  const std::string img = data::list_images((t.root / "data/images/test").string()).at(0);
  auto [rd, od] = test::run_capture("cd " + here.string() + " && " + exe() + " detect --weights tiny.onnx --source " + img);
  INFO(od);
  REQUIRE(rd == 0);
  CHECK(fs::exists(here / "runs" / "detect" / "tiny" / "detections.jsonl"));
  CHECK_FALSE(fs::exists(here / "detect"));
  auto [rd2, od2] = test::run_capture("cd " + here.string() + " && " + exe() + " detect --weights tiny.onnx --source " + img);
  REQUIRE(rd2 == 0);
  CHECK(fs::exists(here / "runs" / "detect" / "tiny2" / "detections.jsonl"));
}

TEST_CASE("the run's final validation is best.ckpt's, and status.json counts its epochs", "[cli][flow]") {
  const auto& t = tiny_run();
  const std::string log = slurp(t.run / "train.log");
  CHECK(log.find("validating best.ckpt (epoch 1)") != std::string::npos);
  CHECK(log.find("final validation (best.ckpt, epoch 1)") != std::string::npos);
  const Json s = read_json_file((t.run / "status.json").string());
  CHECK(s.at("status") == "finished");
  CHECK(s.at("epoch").get<int>() == 1);
}

TEST_CASE("README: the baseline line scores the split the model line scores", "[cli][flow][docs]") {
  const std::string readme = slurp(fs::path(source_dir()) / "README.md");
  const auto a = readme.find("## A user's day");
  REQUIRE(a != std::string::npos);
  const std::string day = readme.substr(a, readme.find("\n## ", a + 4) - a);
  std::istringstream in(day);
  std::vector<std::string> splits;
  const std::regex eval_line(R"(\$B (eval|val) --weights (\S+))"), split(R"(--split (\S+))");
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (!std::regex_search(line, m, eval_line)) continue;
    INFO(line);
    std::smatch s;
    REQUIRE(std::regex_search(line, s, split));  // an eval without --split would score data.val_split
    splits.push_back(s[1]);
  }
  REQUIRE(splits.size() >= 2);
  for (const auto& s : splits) CHECK(s == splits.front());
}

TEST_CASE("set-up installs per purpose: the quickstart gets no test or fuzz packages", "[cli][flow][setup]") {
  const std::string setup = "cd " + source_dir() + " && OMNIDIST_LIST_PACKAGES=1 ";
  // The quickstart's own set-up line (BUILD_TARGETS=omnidist_cli).
  const std::string qs = slurp(fs::path(source_dir()) / "scripts" / "quickstart.sh");
  std::smatch m;
  REQUIRE(std::regex_search(qs, m, std::regex(R"(BUILD_TARGETS=(\S+) bash scripts/setup.sh)")));
  auto [rq, quick] = test::run_capture(setup + "BUILD_TARGETS=" + m[1].str() + " bash scripts/setup.sh");
  REQUIRE(rq == 0);
  CHECK(quick.find("libtorch-dev") != std::string::npos);
  CHECK(quick.find("libopencv-dev") != std::string::npos);
  for (const char* extra : {"clang", "libclang-rt", "texlive", "python3-torch"}) {
    INFO(extra);
    CHECK(quick.find(extra) == std::string::npos);
  }
  // The test command (everything, tests included) gets the suite's extras, not the fuzzers'.
  auto [rt, tests] = test::run_capture(setup + "bash scripts/setup.sh");
  REQUIRE(rt == 0);
  CHECK(tests.find("texlive-latex-base") != std::string::npos);
  CHECK(tests.find("python3-torch") != std::string::npos);
  CHECK(tests.find("clang") == std::string::npos);
  auto [rf, fuzz] = test::run_capture(setup + "OMNIDIST_PURPOSE=fuzz bash scripts/setup.sh");
  REQUIRE(rf == 0);
  CHECK(fuzz.find("libclang-rt-14-dev") != std::string::npos);
  auto [rb, bad] = test::run_capture(setup + "OMNIDIST_PURPOSE=docs bash scripts/setup.sh");
  CHECK(rb != 0);
  CHECK(bad.find("unknown purpose 'docs'") != std::string::npos);
}

TEST_CASE("a speed test timed under load is flagged in speed.json's terms and in the report", "[cli][flow][speed]") {
  // The quickstart's: 268-2116 ms, forward alone slower than forward + NMS.
  CHECK_THAT(engine::timing_load_note(268, 2116, 900, 800),
             Catch::Contains("268.0-2116.0 ms") && Catch::Contains("forward alone (900.0 ms) slower"));
  CHECK(engine::timing_load_note(301, 320, 250, 307).empty());  // an idle machine's
  const fs::path d = test::temp_dir("speed_flag_report");
  test::write_text(d / "y7-d/metrics.json", R"({"overall": {"map50": 0.9}, "per_bin": [], "per_group": {}})");
  test::write_text(d / "y7-d/speed.json", R"J({"imgsz": 320, "fps": 1.5, "median_ms": 650.0, "min_ms": 268.0,
    "max_ms": 2116.0, "iters": 10, "device": "cpu", "threads": 2, "precision": "fp32", "loaded": true,
    "load_note": "runs spread 268.0-2116.0 ms (slowest over twice the fastest)"})J");
  test::write_text(d / "ablation.json", R"({"name": "f", "shift_pp": [0], "models": [
    {"name": "Y7-D", "folder": "y7-d", "kind": "variant", "status": "ok", "metrics": {"0": "y7-d/metrics.json"},
     "speed": "y7-d/speed.json"}]})");
  const auto t = report::speed_table(report::load_ablation_results(d.string()));
  REQUIRE(t.rows.size() == 1);
  std::string row, notes;
  for (const auto& c : t.rows[0]) row += c.text + " | ";
  for (const auto& n : t.notes) notes += n + "\n";
  CHECK(row.find("268.0–2116.0 (loaded)") != std::string::npos);
  CHECK(notes.find("Y7-D: timed under load (runs spread 268.0-2116.0 ms") != std::string::npos);
}
