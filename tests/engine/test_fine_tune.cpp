// train.trainable: a trained checkpoint fine-tuned into a head with more
// outputs (a Laplace distance interval) keeps every weight the file set,
// bit for bit, in the model and in its EMA, while the new rows train; `all`
// trains everything; the held elements survive --resume from the checkpoint
// alone.
#include "catch_torch.hpp"

#include <filesystem>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/engine/held_weights.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/weights_import.hpp"
#include "engine_test_util.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using omnidist::Config;
using omnidist::engine::Trainer;
using omnidist::model::StateDict;

namespace {

const std::string& dataset() {
  static const std::string path = omnidist::test::make_synth_dataset("fine_tune_ds", "ulm", 24, 64, 11);
  return path;
}

Config config(const std::string& name, const fs::path& project, std::vector<std::string> extra = {}) {
  std::vector<std::string> ov{"name=" + name, "project=" + project.string(), "data.dataset=" + dataset(),
                              "data.imgsz=64", "data.workers=0",
                              "model.cfg=" + std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml",
                              "train.batch=4", "train.nbs=4", "train.epochs=2", "train.max_iters=2",
                              "train.plots=false", "train.optimizer=adamw", "hyp.lr0=0.002",
                              "hyp.warmup_epochs=0", "hyp.warmup_min_iters=0", "threads=1"};
  for (auto& e : extra) ov.push_back(e);
  return Config::defaults(ov);
}

// The model's tensors when the first step starts (the fine-tune's init).
struct FirstStepState : omnidist::engine::HookBase {
  StateDict at_start;
  void before_step(Trainer& t) override {
    if (!at_start.empty()) return;
    for (const auto& [k, v] : omnidist::model::state_dict(*t.modules().model)) at_start[k] = v.clone();
  }
};

struct StopAfterFirstEpoch : omnidist::engine::HookBase {
  void after_epoch(Trainer& t) override { t.request_stop("stopping after the first epoch (test)"); }
};

// A trained source: Y7-D (distance, no interval), one short epoch.
const fs::path& source_checkpoint() {
  static const fs::path ckpt = [] {
    auto proj = omnidist::test::temp_dir("fine_tune_source");
    Trainer(config("src", proj, {"train.epochs=1"})).train();
    return proj / "src" / "last.ckpt";
  }();
  return ckpt;
}

// Elements of `a` and `b` that differ, where `mask` (when given) is true.
int64_t differing(const torch::Tensor& a, const torch::Tensor& b, const torch::Tensor& mask = {}) {
  torch::Tensor ne = a.ne(b);
  if (mask.defined()) ne = ne.logical_and(mask);
  return ne.sum().item<int64_t>();
}

const std::vector<std::string>& fine_tune_overrides() {
  static const std::vector<std::string> ov{"model.distance_uncertainty=laplace",
                                           "model.weights=" + source_checkpoint().string()};
  return ov;
}

// The fine-tune, once: its folder and the model's tensors at its first step.
struct FineTune {
  fs::path project;
  StateDict at_start;
};
const FineTune& fine_tuned() {
  static const FineTune run = [] {
    FineTune r{omnidist::test::temp_dir("fine_tune_new"), {}};
    auto first = std::make_shared<FirstStepState>();
    Trainer t(config("ft", r.project, fine_tune_overrides()));
    t.register_hook(first);
    t.train();
    r.at_start = first->at_start;
    return r;
  }();
  return run;
}

}  // namespace

TEST_CASE("fine-tuning a trained checkpoint into a Laplace head holds what it set and trains the new rows",
          "[engine][fine_tune]") {
  omnidist::setup_threads(0);
  omnidist::model::HeadLayout layout;
  // The EMA weights, as model.weights reads a checkpoint.
  const StateDict file = omnidist::model::read_state_dict_file(source_checkpoint().string(), &layout);
  CHECK(layout.from_checkpoint);
  const FineTune& run = fine_tuned();
  const auto ft = omnidist::model::load_checkpoint((run.project / "ft" / "last.ckpt").string());
  CHECK(YAML::Load(ft.config_yaml)["train"]["trainable"].as<std::string>() == "new");  // auto, resolved
  int64_t whole = 0, in_part = 0, held_changed = 0, new_trained = 0;
  for (const auto& [k, init] : run.at_start) {
    const torch::Tensor& m = ft.model.at(k);
    const torch::Tensor& e = ft.ema.at(k);
    auto f = file.find(k);
    REQUIRE(f != file.end());
    auto mask = ft.tensors.find("held_weights/" + k);
    REQUIRE(mask != ft.tensors.end());
    if (mask->second.dim() == 0) {  // held whole: parameters and BatchNorm statistics, at the file's values
      ++whole;
      held_changed += differing(f->second, m) + differing(f->second, e);
      continue;
    }
    ++in_part;  // a head tensor: the file's rows held, the new rows (the Laplace scale) trained
    const torch::Tensor held = mask->second;
    CHECK(held.sum().item<int64_t>() == f->second.numel());
    held_changed += differing(init, m, held) + differing(init, e, held);
    new_trained += differing(init, m, held.logical_not());
  }
  CHECK(whole > 300);
  CHECK(in_part == 9);  // 3 levels × (conv weight, conv bias, ImplicitM)
  CHECK(held_changed == 0);
  CHECK(new_trained > 0);
}

TEST_CASE("train.trainable all trains the weights the file set and new needs weights to hold", "[engine][fine_tune]") {
  omnidist::setup_threads(0);
  auto proj = omnidist::test::temp_dir("fine_tune_all");
  auto ov = fine_tune_overrides();
  ov.push_back("train.trainable=all");
  Trainer(config("all", proj, ov)).train();
  const auto all = omnidist::model::load_checkpoint((proj / "all" / "last.ckpt").string());
  CHECK(YAML::Load(all.config_yaml)["train"]["trainable"].as<std::string>() == "all");
  CHECK_FALSE(omnidist::engine::HeldWeights::from_checkpoint(all));
  const StateDict file = omnidist::model::read_state_dict_file(source_checkpoint().string());
  CHECK(differing(file.at("model.0.conv.weight"), all.model.at("model.0.conv.weight")) > 0);

  CHECK_THROWS_WITH(Trainer(config("none", proj, {"train.trainable=new"})).train(),
                    Catch::Contains("train.trainable") && Catch::Contains("no weights were loaded"));
  CHECK_THROWS_WITH(Trainer(config("same", proj, {"train.trainable=new", "model.weights=" + source_checkpoint().string()})).train(),
                    Catch::Contains("train.trainable") && Catch::Contains("nothing would train"));
  CHECK_THROWS_WITH(Trainer(config("bad", proj, {"train.trainable=some"})).train(),
                    Catch::Contains("train.trainable") && Catch::Contains("auto | all | new"));
}

TEST_CASE("a fine-tune that holds weights resumes bit for bit from its checkpoint alone", "[engine][fine_tune][resume]") {
  omnidist::setup_threads(0);
  const FineTune& run = fine_tuned();
  // The source checkpoint is copied and removed after the first epoch: --resume needs only last.ckpt.
  auto proj = omnidist::test::temp_dir("fine_tune_resume");
  const fs::path copy = proj / "source.ckpt";
  fs::copy_file(source_checkpoint(), copy);
  const std::vector<std::string> ov{"model.distance_uncertainty=laplace", "model.weights=" + copy.string()};
  {
    Trainer first(config("cut", proj, ov));
    first.register_hook(std::make_shared<StopAfterFirstEpoch>());
    CHECK(first.train().epochs_done == 1);
  }
  fs::remove(copy);
  { Trainer(config("cut", proj, ov), /*resume=*/true).train(); }
  const auto a = omnidist::model::load_checkpoint((run.project / "ft" / "last.ckpt").string());
  const auto b = omnidist::model::load_checkpoint((proj / "cut" / "last.ckpt").string());
  CHECK(b.epoch == 2);
  int64_t differ = 0;
  for (const auto& [k, v] : a.model) differ += differing(v, b.model.at(k));
  for (const auto& [k, v] : a.ema) differ += differing(v, b.ema.at(k));
  CHECK(differ == 0);
}
