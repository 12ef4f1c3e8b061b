#include "omnidist/model/benchmark.hpp"

#include <torch/cuda.h>

#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <numeric>

#include <torch/csrc/autograd/profiler_legacy.h>

#include "omnidist/core/error.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/fused_conv.hpp"
#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::model {

void synchronize(const torch::Device& device) {
  if (device.is_cuda()) torch::cuda::synchronize(device.has_index() ? device.index() : -1);
}

Timing summarize(std::vector<double> ms) {
  OD_CHECK(!ms.empty(), "summarize: no timings");
  Timing t;
  t.ms = ms;
  std::sort(ms.begin(), ms.end());
  const std::size_t n = ms.size();
  t.median_ms = n % 2 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
  t.mean_ms = std::accumulate(ms.begin(), ms.end(), 0.0) / double(n);
  t.min_ms = ms.front();
  t.max_ms = ms.back();
  return t;
}

static double time_once(const std::function<void()>& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

Timing time_runs(const std::function<void()>& fn, int warmup, int iters) {
  OD_CHECK(iters >= 1, "time_runs: iters must be >= 1, got ", iters);
  for (int i = 0; i < warmup; ++i) fn();
  std::vector<double> ms;
  for (int i = 0; i < iters; ++i) ms.push_back(time_once(fn));
  return summarize(ms);
}

std::string format_timing(const Timing& t) {
  return fmt::format("median {:.2f} ms (min {:.2f}, max {:.2f}, n {})", t.median_ms, t.min_ms, t.max_ms, t.ms.size());
}

std::string BenchVariant::name() const {
  std::string n = std::string(fuse ? "fused" : "unfused") + (channels_last ? "+channels-last" : "");
  if (precision != Precision::kFP32) n += std::string("+") + precision_name(precision) + (autocast ? "-autocast" : "");
  if (fuse && !fused_act) n += "+separate-act";
  return n;
}

namespace {

// One variant's model and input, and its timings.
struct BenchRun {
  Yolo model;
  torch::Tensor x;
  bool autocast = false;
  torch::ScalarType dtype = torch::kFloat;
  bool fused_act = true;
  std::vector<double> fwd, post;
};

torch::ScalarType compute_dtype(Precision p) {
  return p == Precision::kBF16 ? torch::kBFloat16 : p == Precision::kFP16 ? torch::kHalf : torch::kFloat;
}


// Every variant gets its own model with the reference weights, moved, fused
// and cast as the variant asks, and its own copy of the input.
void prepare_runs(const BenchOptions& o, const YoloOptions& opts, const StateDict& weights, const torch::Tensor& input,
                  std::vector<BenchRun>& runs, std::vector<BenchResult>& results) {
  for (const auto& v : o.variants) {
    Yolo m(opts);
    load_state_dict(*m, weights);
    m->to(o.device);
    m->train(o.train);
    if (v.fuse && !o.train) m->fuse();
    auto x = input.clone();
    if (v.channels_last) {
      compat::module_to_channels_last(*m);
      x = compat::to_channels_last(x);
    }
    const auto dtype = compute_dtype(v.precision);
    const bool autocast = v.autocast && dtype != torch::kFloat;
    if (!autocast && dtype != torch::kFloat) set_compute_dtype(*m, dtype, o.fp32_stem);
    if (v.precision == Precision::kINT8) {
      // Calibrated on the benchmark's own input: the speed does not depend on the scales.
      OD_CHECK(v.fuse && !o.train, "bench: int8 is for fused inference");
      apply_int8(*m, calibrate_int8(*m, {x}, {ClipMethod::kMax, 100, o.int8_fp32_stem}), "bench");
    }
    runs.push_back({m, x, autocast, dtype, v.fused_act, {}, {}});
    BenchResult r;
    r.variant = v;
    r.gflops = m->gflops(o.imgsz) * o.batch;
    results.push_back(r);
  }
}

// One forward of a variant, with its fused-conv and autocast settings.
struct VariantForward {
  const BenchOptions& o;
  bool fused_conv_was;  ///< the fused-conv switch before the benchmark
  ModelOutput operator()(BenchRun& r) const {
    set_fused_conv_enabled(fused_conv_was && r.fused_act);
    compat::AutocastGuard ac(r.autocast, r.x.device().type(), r.dtype);
    auto out = r.model->forward(r.x);
    synchronize(o.device);
    return out;
  }
};

// Training: the forward alone, and the forward with the backward of a
// stand-in loss. The variants take turns so that drift hits them alike.
void time_training(std::vector<BenchRun>& runs, const VariantForward& fwd, const BenchOptions& o) {
  auto step = [&](BenchRun& r) {
    auto out = fwd(r);
    auto loss = torch::zeros({});
    for (const auto& l : out.levels) loss = loss + l.square().mean();
    loss.backward();
    synchronize(o.device);
    for (auto& p : r.model->parameters()) p.mutable_grad() = torch::Tensor();
  };
  for (auto& r : runs)
    for (int i = 0; i < o.warmup; ++i) step(r);
  for (int it = 0; it < o.iters; ++it)
    for (auto& r : runs) {
      r.fwd.push_back(time_once([&] { fwd(r); }));
      r.post.push_back(time_once([&] { step(r); }));
    }
}

// Inference: the forward alone, and the forward with the caller's
// post-processing of the decoded output.
void time_inference(std::vector<BenchRun>& runs, const VariantForward& fwd, const BenchOptions& o) {
  for (auto& r : runs)
    for (int i = 0; i < o.warmup; ++i) fwd(r);
  for (int it = 0; it < o.iters; ++it) {
    for (auto& r : runs) {
      r.fwd.push_back(time_once([&] { fwd(r); }));
      r.post.push_back(time_once([&] {
        auto out = fwd(r);
        if (o.postprocess) o.postprocess(out.decoded);
        synchronize(o.device);
      }));
    }
  }
}

void summarize_runs(const std::vector<BenchRun>& runs, std::vector<BenchResult>& results) {
  for (std::size_t i = 0; i < runs.size(); ++i) {
    results[i].forward = summarize(runs[i].fwd);
    results[i].forward_post = summarize(runs[i].post);
  }
}

// One profiler trace per variant, named after it, of one more inference.
void write_profiles(std::vector<BenchRun>& runs, const VariantForward& fwd, const BenchOptions& o) {
  std::filesystem::create_directories(o.profile_dir);
  for (std::size_t i = 0; i < runs.size(); ++i) {
    torch::autograd::profiler::RecordProfile prof(o.profile_dir + "/" + o.variants[i].name() + ".json");
    auto out = fwd(runs[i]);
    if (o.postprocess) o.postprocess(out.decoded);
  }
}

}  // namespace

std::vector<BenchResult> run_benchmark(const BenchOptions& o) {
  OD_CHECK(o.iters >= 1 && o.warmup >= 0 && o.batch >= 1 && o.imgsz >= 32, "bench: bad sizes");
  OD_CHECK(!o.variants.empty(), "bench: no variants");
  const auto opts = YoloOptions(o.cfg).nc(o.nc).distance(o.distance);
  Yolo reference(opts);
  const StateDict weights = state_dict(*reference);
  std::vector<BenchRun> runs;
  std::vector<BenchResult> results;
  auto input = torch::rand({o.batch, 3, o.imgsz, o.imgsz}).to(o.device);
  prepare_runs(o, opts, weights, input, runs, results);
  c10::optional<compat::InferenceGuard> guard;
  if (!o.train) guard.emplace();
  const VariantForward fwd{o, fused_conv_enabled()};
  if (o.train) {
    time_training(runs, fwd, o);
    summarize_runs(runs, results);
    set_fused_conv_enabled(fwd.fused_conv_was);
    return results;
  }
  time_inference(runs, fwd, o);
  summarize_runs(runs, results);
  if (!o.profile_dir.empty()) write_profiles(runs, fwd, o);
  set_fused_conv_enabled(fwd.fused_conv_was);
  return results;
}

}  // namespace omnidist::model
