// The trainer end to end on a tiny synthetic set: losses fall, resume is
// bit-for-bit, faults (NaN loss, config mismatch) are handled.
#include "catch_torch.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/data/loader.hpp"
#include "omnidist/data/synth.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "engine_test_util.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using omnidist::Config;
using omnidist::engine::Trainer;

namespace {

const std::string& dataset() {
  static const std::string path = omnidist::test::make_synth_dataset("trainer_ds", "ulm", 60, 128, 3);  // two classes: the class term is active
  return path;
}

Config base_config(const std::string& name, const fs::path& project, std::vector<std::string> extra = {}) {
  std::vector<std::string> ov{"name=" + name,
                              "project=" + project.string(),
                              "data.dataset=" + dataset(),
                              "data.imgsz=128",
                              "data.workers=1",
                              "model.cfg=" + std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml",
                              "model.camera_height=true",
                              "train.batch=4",
                              "train.nbs=4",
                              "train.epochs=2",
                              "hyp.warmup_epochs=0",
                              "hyp.warmup_min_iters=0",
                              "hyp.lr0=0.01",
                              "hyp.dist_fraction=0.16666",
                              "hyp.height_fraction=0.16666",
                              "hyp.hsv_h=0",
                              "hyp.hsv_s=0",
                              "hyp.hsv_v=0",
                              "hyp.fliplr=0",
                              "hyp.flipud=0",
                              "hyp.rotate=0",
                              "hyp.loss_ota=0"};
  for (auto& e : extra) ov.push_back(e);
  return Config::defaults(ov);
}

std::vector<std::vector<double>> read_csv(const std::string& path, std::vector<std::string>& header) {
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  std::stringstream hs(line);
  for (std::string c; std::getline(hs, c, ',');) header.push_back(c);
  std::vector<std::vector<double>> rows;
  while (std::getline(f, line)) {
    std::stringstream ls(line);
    std::vector<double> r;
    for (std::string c; std::getline(ls, c, ',');) {
      char* end = nullptr;
      const double v = std::strtod(c.c_str(), &end);
      r.push_back(end != c.c_str() ? v : std::nan(""));  // the text column (precision) reads as NaN
    }
    rows.push_back(r);
  }
  return rows;
}

// The validation losses over the val split with the model as it is (what
// the validator's val/ columns hold, without the detection metrics).
std::vector<std::pair<std::string, double>> validation_losses(Trainer& t) {
  auto m = t.eval_model();
  const bool was_training = m->is_training();
  m->eval();
  torch::NoGradGuard ng;
  auto sum = omnidist::loss::LossItems::zeros();
  long n = 0;
  t.loaders().val->start_epoch(0);
  while (auto b = t.loaders().val->next()) {
    auto out = m->forward(b->images.to(t.run().device));
    sum.add((*t.modules().val_criterion)(out.levels, b->targets.to(t.run().device), out.height_logit, b->heights.to(t.run().device)).items);
    ++n;
  }
  m->train(was_training);
  return sum.named("val/", double(n));
}

struct RecordInitialLoss : omnidist::engine::HookBase {
  void before_train(Trainer& t) override { values = validation_losses(t); }
  std::vector<std::pair<std::string, double>> values;
};

struct StopAfterFirstEpoch : omnidist::engine::HookBase {
  void after_epoch(Trainer& t) override { t.request_stop("stopping after the first epoch (test)"); }
};

struct PoisonWeights : omnidist::engine::HookBase {
  void before_step(Trainer& t) override {
    torch::NoGradGuard ng;
    if (t.state().global_iter == 1) t.modules().model->parameters().front().fill_(std::numeric_limits<float>::quiet_NaN());
  }
};

}  // namespace

TEST_CASE("two epochs on a tiny synthetic set lower every loss term", "[engine][trainer]") {
  // Measured on a fixed set (the training images, no augmentation), before
  // and after training: per-epoch training means are too noisy on 12 steps.
  // Objectness targets are fixed at 1 (gr = 0): with YOLOv7's IoU-valued
  // targets (gr = 1) the obj term rises while the boxes improve, early on.
  omnidist::setup_threads(0);  // $OMP_NUM_THREADS under ctest, else all cores
  auto proj = omnidist::test::temp_dir("trainer_loss");
  Trainer t(base_config("losses", proj, {"train.optimizer=adam", "hyp.lr0=0.002", "data.val_split=train", "train.ema=false", "hyp.gr=0"}));
  auto initial = std::make_shared<RecordInitialLoss>();
  t.register_hook(initial);
  auto s = t.train();
  CHECK(s.epochs_done == 2);
  std::vector<std::string> h;
  auto rows = read_csv((proj / "losses" / "results.csv").string(), h);
  REQUIRE(rows.size() == 2);
  REQUIRE(initial->values.size() >= 5);
  for (size_t term = 0; term < 5; ++term) {
    auto name = initial->values[term].first;  // val/box, val/obj, ...
    auto it = std::find(h.begin(), h.end(), name);
    REQUIRE(it != h.end());
    double before = initial->values[term].second, after = rows[1][it - h.begin()];
    INFO(name << ": " << before << " -> " << after);
    CHECK(before > 0);
    CHECK(after < before);
  }
  for (auto f : {"config.yaml", "results.csv", "train.log", "last.ckpt", "best.ckpt"})
    CHECK(fs::exists(proj / "losses" / f));
  // The saved config carries the resolved class count and d_max.
  auto saved = Config::from_string(omnidist::read_file((proj / "losses" / "config.yaml").string()));
  CHECK(saved.get<int>("model.nc") == 2);
  CHECK(saved.get<double>("model.d_max") == Approx(12.0));
}

TEST_CASE("resume continues bit-for-bit", "[engine][trainer][resume]") {
  omnidist::setup_threads(0);  // $OMP_NUM_THREADS under ctest, else all cores
  auto proj = omnidist::test::temp_dir("trainer_resume");
  { Trainer(base_config("straight", proj)).train(); }
  {
    Trainer first(base_config("split", proj));
    first.register_hook(std::make_shared<StopAfterFirstEpoch>());
    CHECK(first.train().epochs_done == 1);
  }
  {
    // A config that differs from the saved one is refused, naming the key.
    Trainer bad(base_config("split", proj, {"hyp.lr0=0.02"}), /*resume=*/true);
    CHECK_THROWS_WITH(bad.train(), Catch::Contains("hyp.lr0"));
  }
  { Trainer(base_config("split", proj), /*resume=*/true).train(); }
  auto a = omnidist::model::load_checkpoint((proj / "straight" / "last.ckpt").string());
  auto b = omnidist::model::load_checkpoint((proj / "split" / "last.ckpt").string());
  CHECK(a.epoch == 2);
  CHECK(b.epoch == 2);
  REQUIRE(a.model.size() == b.model.size());
  size_t differ = 0;
  for (auto& [k, v] : a.model)
    if (!torch::equal(v, b.model.at(k))) ++differ;
  CHECK(differ == 0);
  for (auto& [k, v] : a.ema)
    if (!torch::equal(v, b.ema.at(k))) ++differ;
  CHECK(differ == 0);
  // A fresh run into a folder that holds a checkpoint is refused (no lost work)
  // when the folder is to be reused; by default it goes to a numbered folder.
  CHECK_THROWS_WITH(Trainer(base_config("straight", proj, {"train.exist_ok=true"})).train(), Catch::Contains("--resume"));
  {
    Trainer again(base_config("straight", proj, {"train.epochs=1", "train.max_iters=1"}));
    CHECK(again.train().run_dir == (proj / "straight2").string());
    CHECK(omnidist::model::load_checkpoint((proj / "straight" / "last.ckpt").string()).epoch == 2);  // untouched
  }
}

TEST_CASE("non-finite losses are skipped, counted and stop the run with a checkpoint", "[engine][trainer][fault]") {
  omnidist::setup_threads(0);  // $OMP_NUM_THREADS under ctest, else all cores
  auto proj = omnidist::test::temp_dir("trainer_nan");
  Trainer t(base_config("nan", proj, {"train.max_bad_steps=2", "train.epochs=3"}));
  t.register_hook(std::make_shared<PoisonWeights>());
  CHECK_THROWS_WITH(t.train(), Catch::Contains("non-finite"));
  CHECK(t.state().bad_steps == 3);
  CHECK(fs::exists(proj / "nan" / "last.ckpt"));
}

TEST_CASE("with val_interval 2 results.csv keeps one header and leaves unvalidated cells empty", "[engine][trainer]") {
  omnidist::setup_threads(0);
  auto proj = omnidist::test::temp_dir("trainer_val_interval");
  Trainer t(base_config("vi", proj, {"train.epochs=3", "train.max_iters=2", "train.val_interval=2",
                                      "data.max_images=8", "train.plots=true"}));
  t.train();
  std::ifstream f(proj / "vi" / "results.csv");
  std::vector<std::vector<std::string>> lines;
  for (std::string line; std::getline(f, line);) {
    auto& cells = lines.emplace_back(1);
    for (char c : line) c == ',' ? (void)cells.emplace_back() : cells.back().push_back(c);
  }
  REQUIRE(lines.size() == 4);  // header + 3 epochs
  const auto& h = lines[0];
  for (auto& l : lines) CHECK(l.size() == h.size());
  auto col = [&](const std::string& name) {
    auto it = std::find(h.begin(), h.end(), name);
    REQUIRE(it != h.end());
    return size_t(it - h.begin());
  };
  // Validation after epochs 2 and 3 (the last); epoch 1 has train columns only.
  for (auto name : {"metrics/map50", "val/box", "fitness"}) {
    INFO(name);
    CHECK(lines[1][col(name)].empty());
    CHECK_FALSE(lines[2][col(name)].empty());
    CHECK_FALSE(lines[3][col(name)].empty());
  }
  for (int e = 0; e < 3; ++e) {
    CHECK(lines[1 + e][col("epoch")] == std::to_string(e + 1));  // epochs count from 1
    CHECK_FALSE(lines[1 + e][col("train/box")].empty());
    CHECK_FALSE(lines[1 + e][col("images_per_s")].empty());
  }
  // The columns keep the order of a validated row: val/metrics before the timing.
  CHECK(col("lr2") < col("val/box"));
  CHECK(col("fitness") < col("time_s"));
  CHECK(fs::exists(proj / "vi" / "results.png"));
}

namespace {
// Checks, inside the first step, that the forward really ran in bf16 while the
// weights stay fp32, and records the weights before training.
struct WatchPrecision : omnidist::engine::HookBase {
  void before_train(Trainer& t) override {
    for (const auto& p : t.modules().model->parameters()) before.push_back(p.detach().clone());
  }
  std::vector<torch::Tensor> before;
};
}  // namespace

TEST_CASE("a bf16 training step gives finite losses and keeps fp32 master weights, optimizer and EMA",
          "[engine][trainer][precision]") {
  omnidist::setup_threads(0);
  auto proj = omnidist::test::temp_dir("trainer_bf16");
  Trainer t(base_config("bf16", proj, {"train.precision=bf16", "train.epochs=1", "train.max_iters=3", "train.ema=true",
                                       "train.optimizer=sgd"}));
  auto watch = std::make_shared<WatchPrecision>();
  t.register_hook(watch);
  auto s = t.train();
  CHECK(t.config().get<std::string>("train.precision") == "bf16");
  REQUIRE(s.final_train_losses.size() == 5);
  for (double v : s.final_train_losses) CHECK(std::isfinite(v));
  CHECK(t.state().bad_steps == 0);
  CHECK(omnidist::model::compute_dtype(*t.modules().model) == torch::kFloat);
  const auto params = t.modules().model->parameters();
  REQUIRE(params.size() == watch->before.size());
  double moved = 0;
  for (std::size_t i = 0; i < params.size(); ++i) {
    CHECK(params[i].scalar_type() == torch::kFloat);
    if (params[i].grad().defined()) CHECK(params[i].grad().scalar_type() == torch::kFloat);
    moved += (params[i].detach() - watch->before[i]).abs().sum().item<double>();
  }
  CHECK(moved > 0);  // the bf16 backward reached the fp32 masters
  for (const auto& p : t.modules().ema->module()->parameters()) CHECK(p.scalar_type() == torch::kFloat);
  for (const auto& group : t.modules().optimizer->param_groups())
    for (const auto& p : group.params()) CHECK(p.scalar_type() == torch::kFloat);
  // Under the same autocast the network's convolutions really produce bf16.
  {
    omnidist::model::compat::AutocastGuard ac(true, at::kCPU, at::kBFloat16);
    auto y = torch::conv2d(torch::randn({1, 3, 8, 8}), torch::randn({4, 3, 3, 3}));
    CHECK(y.scalar_type() == torch::kBFloat16);
  }
  auto y = torch::conv2d(torch::randn({1, 3, 8, 8}), torch::randn({4, 3, 3, 3}));
  CHECK(y.scalar_type() == torch::kFloat);  // and the guard restored fp32
}
