// bf16 training on a working copy with fp32 masters (engine/low_precision_copy.hpp):
// the copy's dtypes, BatchNorm statistics landing on the masters, master
// gradients against an fp32 step's, weights pulled back exactly, and a bf16
// run that resumes bit-for-bit.
#include "catch_torch.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "bf16_tolerance.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/engine/low_precision_copy.hpp"
#include "omnidist/engine/trainer.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "engine_test_util.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using omnidist::Config;
using omnidist::engine::LowPrecisionCopy;
using omnidist::engine::Trainer;
using omnidist::model::Yolo;

namespace {

Yolo tiny_model() {
  torch::manual_seed(0);
  Yolo m(omnidist::model::YoloOptions(std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml")
             .nc(2)
             .distance(true));
  m->train();
  omnidist::model::compat::module_to_channels_last(*m);
  return m;
}

// A smooth fp32 surrogate of the detection loss on the fp32 head outputs.
torch::Tensor surrogate_loss(const omnidist::model::ModelOutput& o) {
  auto s = torch::zeros({});
  for (const auto& l : o.levels) s = s + (l.sigmoid() - 0.25).square().mean();
  return s;
}

torch::nn::BatchNorm2dImpl* first_bn(Yolo& m) {
  for (auto& sub : m->modules(false))
    if (auto* bn = dynamic_cast<torch::nn::BatchNorm2dImpl*>(sub.get())) return bn;
  return nullptr;
}

const std::string& dataset() {
  static const std::string path = omnidist::test::make_synth_dataset("lowp_ds", "ulm", 32, 128, 5);
  return path;
}

Config run_config(const std::string& name, const fs::path& project, std::vector<std::string> extra = {}) {
  std::vector<std::string> ov{"name=" + name, "project=" + project.string(), "data.dataset=" + dataset(),
                              "data.imgsz=128", "data.workers=1",
                              "model.cfg=" + std::string(OMNIDIST_SOURCE_DIR) + "/configs/models/yolov7-tiny.yaml",
                              "train.batch=4", "train.nbs=8",  // 2 micro-batches per step: accumulation on the masters
                              "train.epochs=2", "train.max_iters=4", "train.precision=bf16", "train.plots=false",
                              "hyp.warmup_epochs=0", "hyp.warmup_min_iters=0", "hyp.lr0=0.01", "hyp.hsv_h=0",
                              "hyp.hsv_s=0", "hyp.hsv_v=0", "hyp.fliplr=0", "hyp.flipud=0", "hyp.rotate=0"};
  for (auto& e : extra) ov.push_back(e);
  return Config::defaults(ov);
}

struct StopAfterFirstEpoch : omnidist::engine::HookBase {
  void after_epoch(Trainer& t) override { t.request_stop("stopping after the first epoch (test)"); }
};

}  // namespace

TEST_CASE("a bf16 copy: bf16 weights, fp32 BatchNorm on the masters' statistics, fp32 master gradients near fp32's",
          "[engine][precision]") {
  omnidist::setup_threads(0);
  auto master = tiny_model();
  auto reference = Yolo(std::dynamic_pointer_cast<omnidist::model::YoloImpl>(master->clone()));  // the fp32 step
  LowPrecisionCopy lp(master);
  auto& net = lp.working();
  auto* bn_master = first_bn(master);
  auto* bn_copy = first_bn(net);
  REQUIRE(bn_master);
  REQUIRE(bn_copy);
  size_t bn_params = 0, low = 0;
  for (auto& sub : net->modules(false))
    if (dynamic_cast<torch::nn::BatchNorm2dImpl*>(sub.get()))
      for (const auto& p : sub->parameters()) bn_params += p.scalar_type() == torch::kFloat;
  for (const auto& p : net->parameters()) low += p.scalar_type() == torch::kBFloat16;
  CHECK(bn_params > 0);
  CHECK(low + bn_params == net->parameters().size());  // all but BatchNorm's in bf16
  CHECK(bn_copy->running_var.scalar_type() == torch::kFloat);
  CHECK(net->detect()->anchor_grid.scalar_type() == torch::kFloat);
  for (const auto& p : master->parameters()) CHECK(p.scalar_type() == torch::kFloat);

  torch::manual_seed(1);
  auto x = omnidist::model::compat::to_channels_last(torch::rand({4, 3, 128, 128}));
  {  // Train mode: the copy's forward updates the masters' running statistics (shared, fp32).
    const auto stats_before = bn_master->running_mean.clone();
    auto out = net->forward(x);
    for (const auto& l : out.levels) CHECK(l.scalar_type() == torch::kFloat);  // the loss runs in fp32
    CHECK(std::isfinite(surrogate_loss(out).item<double>()));
    reference->forward(x);
    CHECK(!torch::equal(bn_master->running_mean, stats_before));
    CHECK((bn_master->running_mean - first_bn(reference)->running_mean).abs().max().item<double>() < 0.01);
  }
  // Gradients, with BatchNorm frozen (train.freeze_bn): in train mode a random
  // network's batch statistics on 4 images cancel most of the backbone's
  // gradient, and what is left is of the order of any rounding (autocast
  // differs from fp32 there by as much as the copy does: relative L2 1.26
  // for both). With frozen statistics the comparison means something.
  // Tolerance: the relative L2 difference of all gradients together within
  // bf16's rounding through the model's layers (tests/bf16_tolerance.hpp),
  // each tensor's cosine with fp32's ≥ 0.95 (the lowest are tensors whose
  // gradient is ~1e-9).
  for (auto* m : {&master, &reference})
    for (auto& sub : (*m)->modules(false))
      if (dynamic_cast<torch::nn::BatchNorm2dImpl*>(sub.get())) sub->eval();
  lp.sync_modes();
  CHECK(!bn_copy->is_training());
  CHECK(net->is_training());
  surrogate_loss(reference->forward(x)).backward();
  surrogate_loss(net->forward(x)).backward();
  lp.accumulate_grads();
  for (const auto& p : net->parameters()) CHECK(!p.grad().defined());  // moved onto the masters
  double diff2 = 0, norm2 = 0, worst_cos = 1;
  const auto mp = master->parameters(), rp = reference->parameters();
  for (std::size_t i = 0; i < mp.size(); ++i) {
    REQUIRE(mp[i].grad().defined());
    CHECK(mp[i].grad().scalar_type() == torch::kFloat);
    const auto g = mp[i].grad(), r = rp[i].grad();
    diff2 += (g - r).square().sum().item<double>();
    norm2 += r.square().sum().item<double>();
    const double cos = (g * r).sum().item<double>() / (g.norm().item<double>() * r.norm().item<double>() + 1e-30);
    worst_cos = std::min(worst_cos, cos);
  }
  const double rel = std::sqrt(diff2 / norm2);
  const double tol = omnidist::test::bf16_training_tolerance(omnidist::test::conv_layers(*master));
  INFO("relative L2 difference of the master gradients vs fp32: " << rel << " (tolerance " << tol << "), worst cosine "
                                                                  << worst_cos);
  CHECK(rel < tol);
  CHECK(worst_cos > 0.95);

  // A second micro-batch adds onto the masters in fp32.
  const auto g0 = mp.front().grad().clone();
  surrogate_loss(net->forward(x)).backward();
  lp.accumulate_grads();
  CHECK((mp.front().grad() - 2 * g0).norm().item<double>() < 1e-6 * g0.norm().item<double>());

  // The optimizer steps the masters; the copy then holds them rounded to bf16, exactly.
  torch::optim::SGD opt(master->parameters(), torch::optim::SGDOptions(0.1));
  opt.step();
  lp.pull_weights();
  const auto cp = net->parameters();
  for (std::size_t i = 0; i < mp.size(); ++i) CHECK(torch::equal(cp[i], mp[i].detach().to(cp[i].scalar_type())));
  // A master changed by anyone else (a hook, a restore) reaches the copy at
  // the next sync too; the tensors nobody changed are not copied again.
  std::vector<int64_t> versions;
  for (const auto& c : cp) versions.push_back(c._version());
  {
    torch::NoGradGuard ng;
    mp.back().fill_(0.25);
  }
  lp.sync_weights();
  CHECK(torch::equal(cp.back(), torch::full_like(cp.back(), 0.25)));
  for (std::size_t i = 0; i + 1 < cp.size(); ++i) CHECK(cp[i]._version() == versions[i]);
  CHECK(cp.back()._version() > versions.back());
}

TEST_CASE("a bf16-copy training run resumes bit-for-bit", "[engine][trainer][precision][resume]") {
  omnidist::setup_threads(0);
  auto proj = omnidist::test::temp_dir("lowp_resume");
  // 64 px: bit-exactness does not depend on the image size, and bf16 is slow
  // where the CPU emulates it.
  const std::vector<std::string> small{"data.imgsz=64"};
  { Trainer(run_config("straight", proj, small)).train(); }
  {
    Trainer first(run_config("split", proj, small));
    first.register_hook(std::make_shared<StopAfterFirstEpoch>());
    CHECK(first.train().epochs_done == 1);
  }
  { Trainer(run_config("split", proj, small), /*resume=*/true).train(); }
  auto a = omnidist::model::load_checkpoint((proj / "straight" / "last.ckpt").string());
  auto b = omnidist::model::load_checkpoint((proj / "split" / "last.ckpt").string());
  CHECK(a.epoch == 2);
  CHECK(b.epoch == 2);
  REQUIRE(a.model.size() == b.model.size());
  size_t differ = 0;
  for (auto& [k, v] : a.model) {
    CHECK((!v.is_floating_point() || v.scalar_type() == torch::kFloat));  // fp32 masters in the checkpoint
    if (!torch::equal(v, b.model.at(k))) ++differ;
  }
  for (auto& [k, v] : a.ema)
    if (!torch::equal(v, b.ema.at(k))) ++differ;
  CHECK(differ == 0);
}

TEST_CASE("train.precision_mode selects autocast or the copy and rejects anything else", "[engine][trainer][precision]") {
  omnidist::setup_threads(0);
  auto proj = omnidist::test::temp_dir("lowp_modes");
  {
    Trainer t(run_config("autocast", proj, {"train.precision_mode=autocast", "train.epochs=1", "train.max_iters=2"}));
    auto s = t.train();
    REQUIRE(s.final_train_losses.size() == 5);
    for (double v : s.final_train_losses) CHECK(std::isfinite(v));
  }
  using omnidist::engine::make_low_precision_copy;
  using omnidist::engine::PrecisionMode;
  using omnidist::engine::TrainSettings;
  using omnidist::model::Precision;
  Config c = run_config("x", proj);
  CHECK(TrainSettings::from_config(c).precision_mode == PrecisionMode::kAuto);
  CHECK(make_low_precision_copy(Precision::kBF16, PrecisionMode::kAuto, tiny_model(), torch::kCPU) != nullptr);  // auto on the CPU: copy
  c.set("train.precision_mode", YAML::Node(std::string("autocast")));
  CHECK(TrainSettings::from_config(c).precision_mode == PrecisionMode::kAutocast);
  CHECK(make_low_precision_copy(Precision::kBF16, PrecisionMode::kAutocast, tiny_model(), torch::kCPU) == nullptr);
  c.set("train.precision_mode", YAML::Node(std::string("copy")));
  CHECK(TrainSettings::from_config(c).precision_mode == PrecisionMode::kCopy);
  CHECK(make_low_precision_copy(Precision::kFP32, PrecisionMode::kCopy, tiny_model(), torch::kCPU) == nullptr);  // fp32: no copy
  c.set("train.precision_mode", YAML::Node(std::string("half")));
  CHECK_THROWS_WITH(TrainSettings::from_config(c), Catch::Contains("train.precision_mode"));
}
