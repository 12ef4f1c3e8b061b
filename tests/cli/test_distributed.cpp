// Distributed training through the real binary: N Gloo processes on loopback
// against 1 process on the same global batch (an MLP self-check and the real
// trainer with the YOLO loss), and a worker killed mid-run.
#include "catch_torch.hpp"

#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <regex>
#include <sstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/yolo.hpp"
#include "cli_test_util.hpp"
#include "test_support.hpp"

namespace {
std::string exe() { return std::string(OMNIDIST_BINARY_DIR) + "/omnidist"; }
int run(const std::string& cmd) {
  int s = std::system(cmd.c_str());
  return WIFEXITED(s) ? WEXITSTATUS(s) : 128;
}
torch::Tensor load(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(f)), {});
  REQUIRE(!bytes.empty());
  return torch::pickle_load(bytes).toTensor();
}
}  // namespace

TEST_CASE("2 Gloo processes train to the weights of 1 process on the same global batch", "[distributed]") {
  auto d = omnidist::test::temp_dir("ddp");
  auto w1 = (d / "w1.pt").string(), w2 = (d / "w2.pt").string();
  REQUIRE(run(exe() + " ddp-check --nproc 1 --steps 12 --batch 8 --out " + w1 + " 2>/dev/null") == 0);
  {
    // The command checks itself: rank 0 trains alone too and says the verdict.
    auto [rc, out] = omnidist::test::run_watched(exe() + " ddp-check --nproc 2 --steps 12 --batch 8 --out " + w2);
    INFO(out);
    REQUIRE(rc == 0);
    CHECK(out.find("ddp-check PASS: 2 processes match 1 (max |w_N - w_1| = ") != std::string::npos);
    auto [rc1, out1] = omnidist::test::run_capture(exe() + " ddp-check --steps 2");
    CHECK(rc1 == 0);
    CHECK(out1.find("1 process, nothing to compare") != std::string::npos);
  }
  auto a = load(w1), b = load(w2);
  REQUIRE(a.sizes() == b.sizes());
  CHECK(torch::allclose(a, b, 1e-5, 1e-6));
  // And the training moved the weights (the check is not vacuous).
  REQUIRE(run(exe() + " ddp-check --nproc 1 --steps 1 --batch 8 --out " + w1 + " 2>/dev/null") == 0);
  CHECK_FALSE(torch::allclose(load(w1), b, 1e-3, 1e-3));
}

TEST_CASE("a worker that dies ends the whole run with an error, not a hang", "[distributed]") {
  // The watchdog fails the test if the launcher does not end the survivor.
  auto [rc, out] = omnidist::test::run_watched(exe() + " ddp-check --nproc 2 --steps 1000 --kill-rank 1 --kill-after 2 --timeout 30");
  INFO(out);
  CHECK(rc != 0);
  CHECK(out.find("rank 1 killed by signal 9") != std::string::npos);
}

TEST_CASE("a rendezvous nobody joins times out with a clear error", "[distributed]") {
  // One rank of a world of 2, with no peer: the store times out.
  int port = 20000 + (::getpid() % 20000);
  std::string env = "env RANK=0 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(port) + " ";
  auto [rc, out] = omnidist::test::run_watched(env + exe() + " ddp-check --steps 1 --timeout 3");
  INFO(out);
  CHECK(rc != 0);
}

// The training both trainer DDP tests run: frozen BatchNorm (the only
// batch-dependent layer), no augmentation, SGD, one step per global batch of
// 4, 3-positive, no EMA or clipping.
static std::string ddp_train_args(const std::string& ds) {
  return " train --threads 1 seed=0 data.dataset=" + ds + " model.cfg=" + std::string(OMNIDIST_SOURCE_DIR) +
         "/configs/models/yolov7-tiny.yaml data.imgsz=64 data.workers=0 train.batch=4 train.nbs=4 train.epochs=2"
         " train.optimizer=sgd hyp.lr0=0.01 hyp.warmup_bias_lr=0.01 train.ema=false train.grad_clip=0 train.freeze_bn=true"
         " hyp.loss_ota=0 hyp.rotate=0 hyp.fliplr=0 hyp.flipud=0 hyp.hsv_h=0 hyp.hsv_s=0 hyp.hsv_v=0 train.plots=false";
}

TEST_CASE("the real trainer: 2 Gloo processes on a global batch step like 1 process on it", "[distributed][trainer]") {
  namespace fs = std::filesystem;
  auto d = omnidist::test::temp_dir("ddp_trainer");
  const std::string ds = omnidist::test::write_equal_count_dataset(d / "ds", 8);
  // Frozen BatchNorm (the only batch-dependent layer), no augmentation, SGD,
  // one optimizer step per global batch of 4, 3-positive assignment, no EMA or
  // clipping: after 4 steps the weights must agree whatever the split, to
  // fp32's rounding (train.precision=fp32; the bf16 case is the next test).
  const std::string common =
      ddp_train_args(ds) + " train.precision=fp32 train.save_period=1 eval.batch=8 project=" + (d / "runs").string();
  REQUIRE(run(exe() + common + " name=one 2>" + (d / "one.log").string()) == 0);
  REQUIRE(run(exe() + common + " name=two --nproc 2 2>" + (d / "two.log").string()) == 0);
  auto one = omnidist::model::load_checkpoint((d / "runs/one/last.ckpt").string());
  auto two = omnidist::model::load_checkpoint((d / "runs/two/last.ckpt").string());
  // After epoch 1 of 2: the second epoch's two steps must move the weights
  // far more than the 1-vs-2-process difference (the check is not vacuous).
  auto mid = omnidist::model::load_checkpoint((d / "runs/one/epoch_1.ckpt").string());
  REQUIRE(one.model.size() == two.model.size());
  // Relative difference ||a − b|| / ||a|| of all weights together (< 1e-6) and
  // of each tensor (< 1e-5: a small BatchNorm bias that moved a lot carries
  // the fp32 rounding of summing 8 images' gradients in another order).
  double worst = 0, moved = 0, diff2 = 0, norm2 = 0;
  std::string worst_key;
  for (const auto& [k, a] : one.model) {
    if (!a.is_floating_point() || a.norm().item<double>() == 0) continue;
    const double n = a.norm().item<double>(), dn = (a - two.model.at(k)).norm().item<double>();
    diff2 += dn * dn;
    norm2 += n * n;
    if (dn / n > worst) worst = dn / n, worst_key = k;
    moved = std::max(moved, (a - mid.model.at(k)).norm().item<double>() / n);
  }
  const double overall = std::sqrt(diff2 / norm2);
  INFO("relative difference 1 vs 2 processes: " << overall << " overall, " << worst << " at most (" << worst_key
                                                << "); the last epoch moved a tensor by " << moved);
  CHECK(overall < 1e-6);
  CHECK(worst < 1e-5);
  CHECK(moved > 1e-2);  // ~0.7: the 1/N gradient of an unscaled loss would differ by ~0.3
}

TEST_CASE("bf16 (copy of fp32 masters): 2 Gloo processes step like 1 process, within bf16 rounding",
          "[distributed][trainer][precision]") {
  auto d = omnidist::test::temp_dir("ddp_trainer_bf16");
  const std::string ds = omnidist::test::write_equal_count_dataset(d / "ds", 8);
  // As the fp32 test above, in train.precision=bf16: the gradients are
  // averaged on the fp32 masters, but each rank's bf16 backward sums its own
  // images, so the two runs agree to bf16 rounding, not to fp32's.
  const std::string common = ddp_train_args(ds) + " train.precision=bf16 train.precision_mode=copy eval.batch=8 project=" +
                             (d / "runs").string();
  REQUIRE(run(exe() + common + " name=one 2>" + (d / "one.log").string()) == 0);
  REQUIRE(run(exe() + common + " name=two --nproc 2 2>" + (d / "two.log").string()) == 0);
  REQUIRE(run(exe() + common + " name=fp32 train.precision=fp32 2>" + (d / "fp32.log").string()) == 0);
  auto one = omnidist::model::load_checkpoint((d / "runs/one/last.ckpt").string());
  auto two = omnidist::model::load_checkpoint((d / "runs/two/last.ckpt").string());
  auto f32 = omnidist::model::load_checkpoint((d / "runs/fp32/last.ckpt").string());
  // ||a − b|| / ||a|| over all weights: 1 vs 2 processes in bf16 must be as
  // close as bf16 vs fp32 on one process (the size of bf16's own rounding);
  // measured 3.7e-9 against 5.8e-8.
  auto rel = [&](const omnidist::model::Checkpoint& a, const omnidist::model::Checkpoint& b) {
    double diff2 = 0, norm2 = 0;
    for (const auto& [k, v] : a.model) {
      if (!v.is_floating_point()) continue;
      REQUIRE(v.scalar_type() == torch::kFloat);  // fp32 masters in the checkpoint
      diff2 += (v - b.model.at(k)).square().sum().item<double>();
      norm2 += v.square().sum().item<double>();
    }
    return std::sqrt(diff2 / norm2);
  };
  const double ddp = rel(one, two), precision = rel(one, f32);
  INFO("relative difference bf16 1 vs 2 processes: " << ddp << "; bf16 vs fp32 (1 process): " << precision);
  CHECK(ddp < 1e-3);
  CHECK(ddp <= 2 * precision + 1e-6);
}

namespace {
// ||a − b|| / ||a|| over all floating-point weights of two checkpoints.
double relative_difference(const omnidist::model::StateDict& a, const omnidist::model::StateDict& b) {
  double diff2 = 0, norm2 = 0;
  for (const auto& [k, v] : a) {
    if (!v.is_floating_point()) continue;
    diff2 += (v - b.at(k)).square().sum().item<double>();
    norm2 += v.square().sum().item<double>();
  }
  return std::sqrt(diff2 / norm2);
}

// The largest ||a − b|| / ||a|| of one tensor.
double worst_tensor_difference(const omnidist::model::StateDict& a, const omnidist::model::StateDict& b) {
  double worst = 0;
  for (const auto& [k, v] : a)
    if (v.is_floating_point() && v.norm().item<double>() > 0)
      worst = std::max(worst, (v - b.at(k)).norm().item<double>() / v.norm().item<double>());
  return worst;
}

size_t differing_tensors(const omnidist::model::StateDict& a, const omnidist::model::StateDict& b) {
  size_t n = a.size() == b.size() ? 0 : 1;
  for (const auto& [k, v] : a)
    if (!b.count(k) || !torch::equal(v, b.at(k))) ++n;
  return n;
}

// results.csv without the columns that measure time (they differ from run to run).
std::vector<std::string> csv_without_timings(const std::filesystem::path& csv) {
  std::ifstream f(csv);
  std::vector<std::string> rows;
  std::vector<bool> keep;
  for (std::string line; std::getline(f, line);) {
    std::vector<std::string> cells;
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (keep.empty())
      for (const auto& c : cells) keep.push_back(c.rfind("time", 0) != 0 && c != "images_per_s");
    std::string row;
    for (size_t k = 0; k < cells.size() && k < keep.size(); ++k)
      if (keep[k]) row += cells[k] + ",";
    rows.push_back(row);
  }
  return rows;
}
}  // namespace

TEST_CASE("a non-finite loss on one rank: every rank skips that step, as one process does", "[distributed][trainer]") {
  using omnidist::test::run_watched;
  auto d = omnidist::test::temp_dir("ddp_nan");
  const std::string ds = omnidist::test::write_equal_count_dataset(d / "ds", 8);
  const std::string common = ddp_train_args(ds) + " train.max_bad_steps=3 eval.batch=8 project=" + (d / "runs").string();
  // Global step 1 (epoch 1, second batch) is poisoned: in the one process,
  // and on rank 1 alone of two.
  auto [r1, o1] = run_watched("env OMNIDIST_FAULT=nan_loss:step_1 " + exe() + common + " name=one");
  INFO(o1);
  REQUIRE(r1 == 0);
  auto [r2, o2] = run_watched("env OMNIDIST_FAULT=nan_loss:step_1 OMNIDIST_FAULT_RANK=1 " + exe() + common +
                              " name=two --nproc 2");
  INFO(o2);
  REQUIRE(r2 == 0);
  // Epochs and batches count from 1, as on the progress bar.
  CHECK(o2.find("non-finite loss on 1 of 2 ranks at epoch 1/") != std::string::npos);
  CHECK(std::regex_search(o2, std::regex("non-finite loss on 1 of 2 ranks at epoch 1/[0-9]+ batch 2 ")));
  CHECK(o2.find("weights identical on all 2 ranks") != std::string::npos);
  auto [r3, o3] = run_watched("env -u OMNIDIST_FAULT " + exe() + common + " name=clean");
  REQUIRE(r3 == 0);
  auto one = omnidist::model::load_checkpoint((d / "runs/one/last.ckpt").string());
  auto two = omnidist::model::load_checkpoint((d / "runs/two/last.ckpt").string());
  auto clean = omnidist::model::load_checkpoint((d / "runs/clean/last.ckpt").string());
  const double ddp = relative_difference(one.model, two.model);
  const double skipped = worst_tensor_difference(one.model, clean.model);
  INFO("1 vs 2 processes, both skipping step 1: " << ddp << " (worst tensor "
                                                   << worst_tensor_difference(one.model, two.model)
                                                   << "); skipping vs not, worst tensor: " << skipped);
  CHECK(ddp < 1e-6);
  CHECK(worst_tensor_difference(one.model, two.model) < 1e-5);
  CHECK(skipped > 1e-3);  // the skip changed the weights: both runs really skipped the same step
}

TEST_CASE("SIGINT on one rank, SIGTERM to the launcher: every rank stops at one step, --resume is bit-exact",
          "[distributed][trainer][signal]") {
  using omnidist::test::run_watched;
  namespace fs = std::filesystem;
  auto d = omnidist::test::temp_dir("ddp_signal");
  const std::string ds = omnidist::test::write_equal_count_dataset(d / "ds", 8);
  // 2 steps per epoch, 3 epochs; the EMA and the mid-epoch loss sums are part of what must resume.
  const std::string common = ddp_train_args(ds) + " train.epochs=3 train.ema=true eval.batch=8 project=" +
                             (d / "runs").string() + " --nproc 2";
  auto [rs, os] = run_watched("env -u OMNIDIST_FAULT " + exe() + common + " name=straight");
  INFO(os);
  REQUIRE(rs == 0);
  const auto straight = omnidist::model::load_checkpoint((d / "runs/straight/last.ckpt").string());
  struct Cut {
    const char *name, *fault;
    int code;
  };
  for (const Cut& c : {Cut{"sigint", "OMNIDIST_FAULT=sigint:step_2 OMNIDIST_FAULT_RANK=1", 130},
                       Cut{"sigterm", "OMNIDIST_FAULT=sigterm_parent:step_2 OMNIDIST_FAULT_RANK=0", 143}}) {
    INFO(c.name);
    auto [rc, out] = run_watched("env " + std::string(c.fault) + " " + exe() + common + " name=" + c.name);
    INFO(out);
    CHECK(rc == c.code);  // the launcher exits with the interrupt's code, as each worker does
    CHECK(out.find("last.ckpt saved; continue with: omnidist train --resume") != std::string::npos);
    CHECK(out.find("second signal") == std::string::npos);  // each worker got the signal once
    const fs::path run = d / "runs" / c.name;
    const auto mid = omnidist::model::load_checkpoint((run / "last.ckpt").string());
    CHECK(mid.epoch == 1);  // stopped inside epoch 2, saved with its running sums for every rank
    CHECK(mid.scalars.at("epoch_batch") >= 1);
    CHECK(mid.tensors.count("epoch_sums_per_rank") == 1);
    auto [rr, orr] = run_watched("env -u OMNIDIST_FAULT " + exe() + common + " name=" + c.name + " --resume");
    INFO(orr);
    REQUIRE(rr == 0);
    const auto resumed = omnidist::model::load_checkpoint((run / "last.ckpt").string());
    CHECK(differing_tensors(straight.model, resumed.model) == 0);
    CHECK(differing_tensors(straight.ema, resumed.ema) == 0);
    CHECK(csv_without_timings(run / "results.csv") == csv_without_timings(d / "runs/straight/results.csv"));
  }
}

TEST_CASE("ranks that skip different numbers of bad images still train together", "[distributed][trainer]") {
  using omnidist::test::run_watched;
  auto d = omnidist::test::temp_dir("ddp_uneven");
  const std::string ds = omnidist::test::write_equal_count_dataset(d / "ds", 32);
  // Half the images are text: each rank's shard loses a different number,
  // and some of its batches come out empty.
  for (int i = 0; i < 32; i += 2) {
    char stem[16];
    std::snprintf(stem, sizeof stem, "%03d", i);
    omnidist::test::write_text(d / "ds/images/train" / (std::string(stem) + ".png"), "not an image\n");
  }
  auto [rc, out] = run_watched("env -u OMNIDIST_FAULT " + exe() + ddp_train_args(ds) + " train.epochs=3 eval.batch=8 project=" +
                               (d / "runs").string() + " name=u --nproc 2");
  INFO(out);
  CHECK(rc == 0);
  CHECK(out.find("weights identical on all 2 ranks (checked after each of 3 epoch(s))") != std::string::npos);
}
