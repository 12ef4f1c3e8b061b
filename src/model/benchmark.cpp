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
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::model {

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

std::vector<BenchResult> run_benchmark(const BenchOptions& o) {
  OD_CHECK(o.iters >= 1 && o.warmup >= 0 && o.batch >= 1 && o.imgsz >= 32, "bench: bad sizes");
  OD_CHECK(!o.variants.empty(), "bench: no variants");
  const auto opts = YoloOptions(o.cfg).nc(o.nc).distance(o.distance);
  Yolo reference(opts);
  const StateDict weights = state_dict(*reference);
  struct Run {
    Yolo model;
    torch::Tensor x;
    bool autocast = false;
    torch::ScalarType dtype = torch::kFloat;
    bool fused_act = true;
    std::vector<double> fwd, post;
  };
  std::vector<Run> runs;
  std::vector<BenchResult> results;
  auto input = torch::rand({o.batch, 3, o.imgsz, o.imgsz}).to(o.device);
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
    const auto dtype = v.precision == Precision::kBF16 ? torch::kBFloat16
                       : v.precision == Precision::kFP16 ? torch::kHalf
                                                         : torch::kFloat;
    const bool autocast = v.autocast && dtype != torch::kFloat;
    if (!autocast && dtype != torch::kFloat) set_compute_dtype(*m, dtype, o.fp32_stem);
    runs.push_back({m, x, autocast, dtype, v.fused_act, {}, {}});
    BenchResult r;
    r.variant = v;
    r.gflops = m->gflops(o.imgsz) * o.batch;
    results.push_back(r);
  }
  c10::optional<compat::InferenceGuard> guard;
  if (!o.train) guard.emplace();
  const bool fused_conv_was = fused_conv_enabled();
  const bool sync = o.device.is_cuda();
  auto fwd = [&](Run& r) {
    set_fused_conv_enabled(fused_conv_was && r.fused_act);
    compat::AutocastGuard ac(r.autocast, r.x.device().type(), r.dtype);
    auto out = r.model->forward(r.x);
    if (sync) torch::cuda::synchronize(o.device.has_index() ? o.device.index() : -1);
    return out;
  };
  if (o.train) {
    auto step = [&](Run& r) {
      auto out = fwd(r);
      auto loss = torch::zeros({});
      for (const auto& l : out.levels) loss = loss + l.square().mean();
      loss.backward();
      if (sync) torch::cuda::synchronize(o.device.has_index() ? o.device.index() : -1);
      for (auto& p : r.model->parameters()) p.mutable_grad() = torch::Tensor();
    };
    for (auto& r : runs)
      for (int i = 0; i < o.warmup; ++i) step(r);
    for (int it = 0; it < o.iters; ++it)
      for (auto& r : runs) {
        r.fwd.push_back(time_once([&] { fwd(r); }));
        r.post.push_back(time_once([&] { step(r); }));
      }
    for (std::size_t i = 0; i < runs.size(); ++i) {
      results[i].forward = summarize(runs[i].fwd);
      results[i].forward_post = summarize(runs[i].post);
    }
    set_fused_conv_enabled(fused_conv_was);
    return results;
  }
  for (auto& r : runs)
    for (int i = 0; i < o.warmup; ++i) fwd(r);
  for (int it = 0; it < o.iters; ++it) {
    for (auto& r : runs) {
      r.fwd.push_back(time_once([&] { fwd(r); }));
      r.post.push_back(time_once([&] {
        auto out = fwd(r);
        if (o.postprocess) o.postprocess(out.decoded);
        if (sync) torch::cuda::synchronize(o.device.has_index() ? o.device.index() : -1);
      }));
    }
  }
  for (std::size_t i = 0; i < runs.size(); ++i) {
    results[i].forward = summarize(runs[i].fwd);
    results[i].forward_post = summarize(runs[i].post);
  }
  if (!o.profile_dir.empty()) {
    std::filesystem::create_directories(o.profile_dir);
    for (std::size_t i = 0; i < runs.size(); ++i) {
      torch::autograd::profiler::RecordProfile prof(o.profile_dir + "/" + o.variants[i].name() + ".json");
      auto out = fwd(runs[i]);
      if (o.postprocess) o.postprocess(out.decoded);
    }
  }
  set_fused_conv_enabled(fused_conv_was);
  return results;
}

}  // namespace omnidist::model
