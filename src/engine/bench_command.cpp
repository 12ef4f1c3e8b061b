#include "omnidist/engine/bench_command.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/engine/low_precision_copy.hpp"
#include "omnidist/eval/depth_distance.hpp"
#include "omnidist/eval/nms.hpp"
#include "omnidist/model/fused_conv.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo.hpp"
#include "omnidist/track/tracker_benchmark.hpp"

namespace omnidist::engine {

namespace {

using namespace omnidist::model;

void bench_tracker(const BenchRequest& r) {
  const auto t = track::bench_tracker(r.tracker_objects, std::max(r.o.iters, 50), r.o.warmup);
  std::printf("tracker: %d objects per frame, %d frames (+%d warm-up), %.1f tracks out per frame\n", t.objects,
              t.frames, r.o.warmup, t.mean_tracks);
  std::printf("  update       %s  per frame\n", format_timing(t.per_frame).c_str());
}

void bench_depth_model(const BenchRequest& r, const BenchOptions& b) {
  if (r.depth_input < 14)
    throw Error("--depth-input-size: must be >= 14 (one patch), got " + std::to_string(r.depth_input));
  DepthBenchOptions o;
  o.arch = r.depth_arch;
  o.weights = r.depth_weights;
  o.device = b.device;
  std::tie(o.width, o.height) = eval::depth_anything_input_size(b.imgsz, b.imgsz, r.depth_input);
  o.batch = b.batch;
  o.iters = b.iters;
  o.warmup = b.warmup;
  o.precisions.clear();
  for (const auto& p : split_precisions(r.precisions)) {
    const auto choice = resolve_precision(p, precision_target(o.device));
    if (choice.precision == Precision::kINT8) throw Error("--precision int8 is for the detector, not the depth model");
    std::printf("precision %s\n", choice.reason.c_str());
    o.precisions.push_back(choice.precision);
  }
  const auto results = run_depth_benchmark(o);
  std::printf("depth model Depth-Anything-V2 %s%s  image %dx%d → input %dx%d  batch %d  device %s  threads %d  iters %d (+%d warm-up)\n",
              o.arch.c_str(), o.weights.empty() ? " (initial weights)" : "", b.imgsz, b.imgsz, o.width, o.height,
              o.batch, o.device.str().c_str(), at::get_num_threads(), o.iters, o.warmup);
  for (const auto& res : results) {
    std::printf("[%s]  GFLOPs/batch %.1f\n", precision_name(res.precision), res.gflops);
    std::printf("  forward      %s  FPS %.2f  GFLOP/s %.1f\n", format_timing(res.forward).c_str(),
                res.forward.fps(o.batch), res.gflop_per_s());
  }
}

// --precision fp32,bf16: every layout variant in each precision, interleaved
// ("bf16-autocast": that precision through autocast on fp32 weights).
std::vector<BenchVariant> precision_variants(const BenchRequest& r, const std::vector<BenchVariant>& layouts,
                                             const torch::Device& device) {
  std::vector<BenchVariant> vs;
  const std::string suffix = "-autocast";
  for (auto p : split_precisions(r.precisions)) {
    const bool tagged = p.size() > suffix.size() && p.compare(p.size() - suffix.size(), suffix.size(), suffix) == 0;
    const bool ac = r.autocast || tagged;
    if (tagged) p.resize(p.size() - suffix.size());
    const auto choice = resolve_precision(p, precision_target(device));
    std::printf("precision %s%s\n", choice.reason.c_str(), ac ? " (autocast)" : "");
    for (auto v : layouts) {
      if (choice.precision == Precision::kINT8 && !v.fuse) continue;  // int8 runs fused models only
      v.precision = choice.precision;
      v.autocast = ac;
      vs.push_back(v);
    }
  }
  return vs;
}

// Each fused variant with the conv + activation primitive (on), with separate ops (off), or both.
std::vector<BenchVariant> fused_act_variants(const std::string& fused_act, const std::vector<BenchVariant>& in) {
  if (fused_act != "on" && fused_act != "off" && fused_act != "both")
    throw Error("--fused-act: expected on, off or both, got '" + fused_act + "'");
  std::vector<BenchVariant> vs;
  for (auto v : in) {
    if (fused_act != "off" || !v.fuse) vs.push_back(v);
    if (fused_act != "on" && v.fuse) {
      v.fused_act = false;
      vs.push_back(v);
    }
  }
  return vs;
}

// A smooth fp32 surrogate of the detection loss on the fp32 head outputs.
torch::Tensor surrogate_loss(const ModelOutput& out) {
  auto s = torch::zeros({});
  for (const auto& l : out.levels) s = s + (l.sigmoid() - 0.25).square().mean();
  return s;
}

void bench_train_copy(const BenchOptions& o) {
  struct Variant {
    const char* name;
    Yolo master{nullptr};
    std::unique_ptr<LowPrecisionCopy> lp;
    std::unique_ptr<torch::optim::SGD> opt;
    std::vector<double> ms;
  };
  std::vector<Variant> vs(3);
  for (int k = 0; k < 3; ++k) {
    Variant& v = vs[size_t(k)];
    v.name = k == 0 ? "fp32" : k == 1 ? "bf16 copy, BN fp32" : "bf16 copy, BN bf16";
    torch::manual_seed(0);
    v.master = Yolo(YoloOptions(o.cfg).nc(o.nc).distance(o.distance));
    v.master->train();
    compat::module_to_channels_last(*v.master);
    if (k > 0) {
      LowPrecisionCopyOptions lo;
      lo.batchnorm_fp32 = k == 1;
      v.lp = std::make_unique<LowPrecisionCopy>(v.master, lo);
    }
    v.opt = std::make_unique<torch::optim::SGD>(v.master->parameters(), torch::optim::SGDOptions(1e-3));
  }
  torch::manual_seed(3);
  const auto x = compat::to_channels_last(torch::rand({o.batch, 3, o.imgsz, o.imgsz}));
  auto step = [&](Variant& v) {
    auto& net = v.lp ? v.lp->working() : v.master;
    surrogate_loss(net->forward(x)).backward();
    if (v.lp) v.lp->accumulate_grads();
    v.opt->step();
    v.opt->zero_grad();
    if (v.lp) v.lp->pull_weights();
  };
  for (int w = 0; w < std::max(1, o.warmup); ++w)
    for (auto& v : vs) step(v);  // oneDNN primitive creation
  for (int round = 0; round < o.iters; ++round)
    for (auto& v : vs) {
      const auto t0 = std::chrono::steady_clock::now();
      step(v);
      v.ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
    }
  std::printf("training step of %s  nc %d  imgsz %d  batch %d  threads %d  rounds %d (+%d warm-up)\n", o.cfg.c_str(),
              o.nc, o.imgsz, o.batch, at::get_num_threads(), o.iters, std::max(1, o.warmup));
  for (auto& v : vs) std::sort(v.ms.begin(), v.ms.end());
  for (auto& v : vs)
    std::printf("%-20s median %.0f ms (min %.0f, max %.0f, n %zu)  %.2fx fp32\n", v.name, v.ms[v.ms.size() / 2],
                v.ms.front(), v.ms.back(), v.ms.size(), vs[0].ms[vs[0].ms.size() / 2] / v.ms[v.ms.size() / 2]);
}

void bench_detector(const BenchRequest& r, BenchOptions o) {
  std::vector<BenchVariant> layouts;
  if (r.variants == "all")
    layouts = {{false, false}, {true, false}, {false, true}, {true, true}};
  else if (r.variants.empty())
    layouts = {{r.fuse, r.channels_last}};
  else
    throw Error("--variants: expected 'all', got '" + r.variants + "'");
  o.variants = fused_act_variants(r.fused_act, precision_variants(r, layouts, o.device));
  std::printf("%s\n", fused_conv_status().c_str());
  const auto nms = eval::NmsOptions().conf_thres(r.conf);
  o.postprocess = [&](const torch::Tensor& d) { eval::non_max_suppression(d, o.nc, nms); };
  const auto results = run_benchmark(o);
  std::printf("model %s  nc %d  imgsz %d  batch %d  device %s  threads %d  iters %d (+%d warm-up)\n", o.cfg.c_str(),
              o.nc, o.imgsz, o.batch, o.device.str().c_str(), at::get_num_threads(), o.iters, o.warmup);
  for (const auto& res : results) {
    std::printf("[%s]  GFLOPs/batch %.2f\n", res.variant.name().c_str(), res.gflops);
    std::printf("  forward      %s  FPS %.2f  GFLOP/s %.1f\n", format_timing(res.forward).c_str(),
                res.forward.fps(o.batch), res.gflop_per_s(res.forward));
    std::printf("  %-12s %s  FPS %.2f  GFLOP/s %.1f\n", o.train ? "fwd+backward" : "forward+nms",
                format_timing(res.forward_post).c_str(), res.forward_post.fps(o.batch), res.gflop_per_s(res.forward_post));
  }
}

}  // namespace

void run_bench(const BenchRequest& r) {
  BenchOptions o = r.o;
  o.device = device_from_string(r.device);
  check_range("detect.conf", r.conf);
  if (r.tracker_objects >= 0) return bench_tracker(r);
  if (o.cfg.empty() == r.depth_arch.empty())
    throw Error("bench: give --model (a detector) or --depth-model (Depth-Anything-V2)");
  if (!r.depth_arch.empty()) return bench_depth_model(r, o);
  if (r.train_copy) {
    if (o.iters < 1) throw Error("--iters: --train-copy needs at least one round");
    return bench_train_copy(o);
  }
  bench_detector(r, o);
}

}  // namespace omnidist::engine
