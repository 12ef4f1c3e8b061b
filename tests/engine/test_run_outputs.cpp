// What a run folder holds after one epoch on the micro dataset (the synthetic
// boat set of configs/ablations/micro.yaml): every file a YOLO user expects,
// non-empty and decodable, and TensorBoard scalars equal to results.csv.
#include "catch_torch.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <sstream>

#include "../core/tb_reader.hpp"
#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/json_io.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/synth.hpp"
#include "omnidist/engine/checkpoint_loading.hpp"
#include "omnidist/engine/evaluator.hpp"
#include "omnidist/engine/run_outputs.hpp"
#include "omnidist/engine/trainer.hpp"
#include "engine_test_util.hpp"
#include "python_clients.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using omnidist::Config;
using omnidist::engine::Trainer;

namespace {

const std::string& micro_dataset() {
  static const std::string path = omnidist::test::make_synth_dataset("run_outputs_ds", "boat", 30, 64, 1);
  return path;
}

Config micro_config(const fs::path& project, std::vector<std::string> extra = {}) {
  std::vector<std::string> ov{"name=exp", "project=" + project.string(), "data.dataset=" + micro_dataset(),
                              "model.cfg=" + std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml",
                              "data.imgsz=64", "data.workers=1", "train.epochs=1", "train.max_iters=2",
                              "train.batch=4", "train.nbs=4", "eval.batch=4", "hyp.warmup_epochs=0",
                              "hyp.warmup_min_iters=1", "train.plots=true"};
  for (auto& e : extra) ov.push_back(e);
  return Config::defaults(ov);
}

}  // namespace

TEST_CASE("one epoch on the micro dataset leaves every expected file and TensorBoard reads back", "[engine][outputs]") {
  omnidist::setup_threads(0);
  const auto proj = omnidist::test::temp_dir("run_outputs");
  Trainer t(micro_config(proj, {"train.precision=fp32"}));  // the precision column says what ran: fp32 asked
  t.train();
  const fs::path run = proj / "exp";
  for (const char* f : {"config.yaml", "results.csv", "results.png", "train.log", "last.ckpt", "best.ckpt",
                        "labels.jpg", "train_batch0.jpg", "train_batch1.jpg", "val_batch0_labels.jpg",
                        "val_batch0_pred.jpg", "confusion_matrix.png", "pr_curve.png", "P_curve.png", "R_curve.png",
                        "F1_curve.png", "distance_scatter.png", "distance_error_hist.png", "distance_bins.png"}) {
    INFO(f);
    REQUIRE(fs::exists(run / f));
    CHECK(fs::file_size(run / f) > 0);
    const std::string ext = fs::path(f).extension().string();
    if (ext == ".png" || ext == ".jpg") {
      const cv::Mat img = cv::imread((run / f).string());
      CHECK(img.cols >= 64);
      CHECK(img.rows >= 64);
    }
  }
  // The event file: framing and CRCs checked by the independent reader.
  std::vector<fs::path> events;
  for (auto& e : fs::directory_iterator(run))
    if (e.path().filename().string().rfind("events.out.tfevents.", 0) == 0) events.push_back(e.path());
  REQUIRE(events.size() == 1);
  const auto ev = tbtest::read_events(events[0].string());
  REQUIRE(!ev.empty());
  CHECK(ev[0].file_version == "brain.Event:2");
  std::map<std::string, std::pair<int64_t, float>> scalars;
  std::map<std::string, tbtest::Value> images;
  for (const auto& e : ev)
    for (const auto& v : e.values) {
      if (v.has_simple) scalars[v.tag] = {e.step, v.simple};
      if (v.has_image) images[v.tag] = v;
    }
  // Every results.csv column but the epoch, with its value (float precision), at step = epoch.
  std::ifstream f(run / "results.csv");
  std::string header, row;
  std::getline(f, header);
  std::getline(f, row);
  std::vector<std::string> keys, cells;
  std::stringstream hs(header), rs(row);
  for (std::string c; std::getline(hs, c, ',');) keys.push_back(c);
  for (std::string c; std::getline(rs, c, ',');) cells.push_back(c);
  REQUIRE(keys.size() == cells.size());
  for (size_t k = 0; k < keys.size(); ++k) {
    if (keys[k] == "epoch") continue;
    INFO(keys[k] << " = " << cells[k]);
    if (keys[k] == "precision") {  // the one text column: what ran, not a scalar
      CHECK(cells[k] == "fp32");
      CHECK_FALSE(scalars.count(keys[k]));
      continue;
    }
    REQUIRE(scalars.count(keys[k]));
    CHECK(scalars[keys[k]].first == 0);
    const double want = std::stod(cells[k]);
    if (std::isnan(want))
      CHECK(std::isnan(scalars[keys[k]].second));
    else
      CHECK(scalars[keys[k]].second == Approx(want).epsilon(1e-5).margin(1e-12));
  }
  for (const char* lr : {"lr0", "lr1", "lr2"}) CHECK(scalars.count(lr));
  // TensorBoard's own reader (PyPI tensorboard, event_accumulator) sees the
  // same scalars and images.
  if (const std::string py = omnidist::test::client_python("tensorboard"); py.empty()) {
    OD_SKIP_MISSING("tensorboard in .venv-clients (bash scripts/setup_clients.sh)");
  } else {
    const std::string json_out = (proj / "tb.json").string();
    const std::string cmd = "'" + py + "' '" + omnidist::test::client_script("tb_read.py") + "' '" +
                            events[0].string() + "' > '" + json_out + "'";
    REQUIRE(std::system(cmd.c_str()) == 0);
    const auto tb = omnidist::read_json_file(json_out);
    for (size_t k = 0; k < keys.size(); ++k) {
      if (keys[k] == "epoch" || keys[k] == "precision") continue;
      INFO("TensorBoard: " << keys[k] << " = " << cells[k]);
      REQUIRE(tb.at("scalars").contains(keys[k]));
      const auto& series = tb.at("scalars").at(keys[k]);
      REQUIRE(series.size() == 1);
      CHECK(series[0][0].get<int64_t>() == 0);
      const double want = std::stod(cells[k]);
      if (std::isnan(want))
        CHECK(series[0][1].is_null());
      else
        CHECK(series[0][1].get<double>() == Approx(want).epsilon(1e-5).margin(1e-12));
    }
    CHECK(tb.at("scalars").size() == scalars.size());
    for (const char* tag : {"val_batch0_pred", "val_batch0_labels", "train_batch0", "labels"}) {
      INFO("TensorBoard image " << tag);
      REQUIRE(tb.at("images").contains(tag));
      CHECK(tb.at("images").at(tag)[0][1].get<int>() == images[tag].width);
    }
  }
  for (const char* tag : {"val_batch0_pred", "val_batch0_labels", "train_batch0", "labels"}) {
    INFO(tag);
    REQUIRE(images.count(tag));
    const auto& im = images[tag];
    const cv::Mat dec = cv::imdecode(std::vector<uchar>(im.encoded.begin(), im.encoded.end()), cv::IMREAD_COLOR);
    CHECK(dec.rows == im.height);
    CHECK(dec.cols == im.width);
  }
}

TEST_CASE("run folders: a taken name is numbered, exist_ok reuses it, resume keeps it", "[engine][outputs]") {
  using omnidist::engine::resolve_run_dir;
  const auto proj = omnidist::test::temp_dir("run_numbering");
  std::string name = "exp";
  CHECK(resolve_run_dir(proj.string(), name, false, false) == (proj / "exp").string());
  CHECK(name == "exp");
  fs::create_directories(proj / "exp");  // an empty folder is not taken
  CHECK(resolve_run_dir(proj.string(), name, false, false) == (proj / "exp").string());
  omnidist::test::write_text(proj / "exp" / "results.csv", "epoch\n");
  CHECK(resolve_run_dir(proj.string(), name, false, false) == (proj / "exp2").string());
  CHECK(name == "exp2");
  omnidist::test::write_text(proj / "exp2" / "x", "x");
  name = "exp";
  CHECK(resolve_run_dir(proj.string(), name, false, false) == (proj / "exp3").string());
  name = "exp";
  CHECK(resolve_run_dir(proj.string(), name, true, false) == (proj / "exp").string());
  CHECK(resolve_run_dir(proj.string(), name, false, true) == (proj / "exp").string());
  CHECK(name == "exp");
}

namespace {
// A user hook (Trainer::register_hook): what it finds at the end of each
// epoch, and a metric of its own for the output hooks after it.
struct UserHook : omnidist::engine::HookBase {
  void after_epoch(Trainer& t) override {
    const fs::path run(t.run().dir);
    const auto& v = t.record().metrics.values();
    auto has = [&](const std::string& k) {
      return std::any_of(v.begin(), v.end(), [&](const auto& kv) { return kv.first == k; });
    };
    saw_fitness.push_back(has("fitness") && has("val/total"));
    std::ifstream f(run / "results.csv");
    long lines = 0;
    for (std::string l; std::getline(f, l);) ++lines;
    saw_csv_rows.push_back(lines - 1);
    saw_last_epoch.push_back(fs::exists(run / "last.ckpt") ? t.state().start_epoch : -1);
    t.record_metric("user/epoch_seen", t.state().epoch + 1);
  }
  std::vector<bool> saw_fitness;
  std::vector<long> saw_csv_rows, saw_last_epoch;
};
}  // namespace

TEST_CASE("user hooks run after the standard hooks and before the output hooks", "[engine][outputs][hooks]") {
  omnidist::setup_threads(0);
  const auto proj = omnidist::test::temp_dir("run_outputs_user_hook");
  Trainer t(micro_config(proj, {"train.epochs=2", "train.plots=false"}));
  auto hook = std::make_shared<UserHook>();
  t.register_hook(hook);
  t.train();
  REQUIRE(hook->saw_fitness.size() == 2);
  for (int e = 0; e < 2; ++e) {
    INFO("epoch " << e + 1);
    CHECK(hook->saw_fitness[e]);               // validated and put (ValidationHook)
    CHECK(hook->saw_csv_rows[e] == e + 1);     // this epoch's row written (CsvHook)
    CHECK(hook->saw_last_epoch[e] == e + 1);   // last.ckpt committed this epoch (CheckpointHook)
  }
  // What it put reaches TensorBoard (written after it) but not results.csv (before it).
  std::vector<fs::path> events;
  for (auto& e : fs::directory_iterator(proj / "exp"))
    if (e.path().filename().string().rfind("events.out.tfevents.", 0) == 0) events.push_back(e.path());
  REQUIRE(events.size() == 1);
  std::map<int64_t, float> seen;
  for (const auto& e : tbtest::read_events(events[0].string()))
    for (const auto& v : e.values)
      if (v.has_simple && v.tag == "user/epoch_seen") seen[e.step] = v.simple;
  CHECK(seen == std::map<int64_t, float>{{0, 1.0f}, {1, 2.0f}});
  CHECK(omnidist::read_file((proj / "exp" / "results.csv").string()).find("user/") == std::string::npos);
}

namespace {
// What status.json and results.csv say at the start of each epoch.
struct StatusHook : omnidist::engine::HookBase {
  void before_epoch(Trainer& t) override {
    const auto s = omnidist::read_json_file(t.run().dir + "/status.json");
    status.push_back(s.at("status").get<std::string>());
    epochs_done.push_back(s.at("epoch").get<int>());
  }
  std::vector<std::string> status;
  std::vector<int> epochs_done;
};
}  // namespace

TEST_CASE("status.json counts epochs as results.csv does, from 1 and the final validation is best.ckpt's",
          "[engine][outputs]") {
  omnidist::setup_threads(0);
  const auto proj = omnidist::test::temp_dir("run_outputs_status");
  Trainer t(micro_config(proj, {"train.epochs=3", "train.plots=true", "train.precision=fp32", "precision=fp32"}));
  auto hook = std::make_shared<StatusHook>();
  t.register_hook(hook);
  t.train();
  CHECK(hook->status == std::vector<std::string>{"running", "running", "running"});
  CHECK(hook->epochs_done == std::vector<int>{0, 1, 2});  // each epoch done is said at once
  const auto s = omnidist::read_json_file((proj / "exp" / "status.json").string());
  CHECK(s.at("status") == "finished");
  CHECK(s.at("epoch").get<int>() == 3);
  std::ifstream f(proj / "exp" / "results.csv");
  std::string line;
  std::getline(f, line);
  std::vector<long> epochs;
  while (std::getline(f, line)) epochs.push_back(std::stol(line.substr(0, line.find(','))));
  CHECK(epochs == std::vector<long>{1, 2, 3});
  // The final validation is best.ckpt's: the same numbers as evaluating best.ckpt itself.
  const int best = t.record().best.epoch() + 1;
  CHECK(t.record().final_source == "best.ckpt, epoch " + std::to_string(best));
  REQUIRE(t.record().final_val.report);
  const auto lm = omnidist::engine::load_model_checkpoint((proj / "exp" / "best.ckpt").string(), torch::kCPU, true);
  auto eo = t.settings().eval;
  eo.progress = false;
  const auto direct = omnidist::engine::Evaluator(lm.model, eo, torch::kCPU).run(*t.loaders().val, nullptr);
  CHECK(t.record().final_val.report->overall.map50 == Approx(direct.overall.map50).margin(1e-12));
  CHECK(t.record().final_val.report->overall.n_pred == direct.overall.n_pred);
  CHECK(omnidist::read_file((proj / "exp" / "train.log").string()).find("final validation (best.ckpt, epoch " +
                                                                         std::to_string(best) + ")") != std::string::npos);
}
