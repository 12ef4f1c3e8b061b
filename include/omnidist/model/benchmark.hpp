#pragma once
// Latency measurement for `omnidist bench` (and bench/): warm-up runs are
// excluded, every timed run is kept, the median is the headline figure.
// Several variants (fused / channels-last) are timed interleaved, round by
// round, so that load from other processes on a busy machine affects them
// alike and their ratios stay meaningful.
#include <functional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/precision.hpp"

namespace omnidist::model {

struct Timing {
  std::vector<double> ms;  ///< per timed run
  double median_ms = 0, mean_ms = 0, min_ms = 0, max_ms = 0;
  double fps(int batch) const { return median_ms > 0 ? 1000.0 * batch / median_ms : 0.0; }
};

/// Waits for a CUDA device (no-op on the CPU), so that a timing covers the
/// work and not just its launch.
void synchronize(const torch::Device& device);
/// Median/mean/min/max of `ms`.
Timing summarize(std::vector<double> ms);
/// Runs `fn` `warmup` times untimed, then `iters` times timed (steady clock).
Timing time_runs(const std::function<void()>& fn, int warmup, int iters);
/// "median 12.34 ms (min 12.00, max 13.10, n 10)".
std::string format_timing(const Timing& t);

struct BenchVariant {
  bool fuse = false;
  bool channels_last = false;
  Precision precision = Precision::kFP32;
  /// Low precision through autocast on fp32 weights (as training runs)
  /// instead of a model cast to `precision` (set_compute_dtype).
  bool autocast = false;
  /// Fused models only: conv + activation as one oneDNN primitive
  /// (model/fused_conv.hpp) where built; false times LibTorch's conv2d and
  /// the activation as separate ops ("+separate-act").
  bool fused_act = true;
  std::string name() const;
};

struct BenchOptions {
  std::string cfg;
  /// Where the models and the input live. On CUDA every timed run ends with
  /// a device synchronisation, so a time is the work's, not its launch's.
  torch::Device device = torch::kCPU;
  int nc = 1;
  bool distance = true;
  int imgsz = 1024;
  int batch = 1;
  int iters = 10;
  int warmup = 2;
  std::vector<BenchVariant> variants{BenchVariant{}};
  /// Low-precision variants: leading layers kept fp32 (set_compute_dtype).
  int fp32_stem = kDefaultFp32StemLayers;
  /// int8 variants: leading layers kept fp32 (quant.fp32_stem).
  int int8_fp32_stem = kDefaultInt8Fp32StemLayers;
  /// Training-step timing instead: train mode, autograd on; `forward` times the
  /// forward pass, `forward_post` forward + backward of a surrogate loss
  /// (mean square of the logits, in fp32). No fuse; the optimizer is not timed.
  bool train = false;
  /// When set: after timing, one more forward per variant under the autograd
  /// profiler, a Chrome trace per variant written to <dir>/<variant>.json
  /// (bench/profile_summary.py sums it per op).
  std::string profile_dir;
  /// Post-processing timed with the forward pass (e.g. NMS on out.decoded).
  std::function<void(const torch::Tensor& decoded)> postprocess;
};

struct BenchResult {
  BenchVariant variant;
  double gflops = 0;  ///< per batch, analytic (Yolo::gflops · batch)
  Timing forward, forward_post;
  double gflop_per_s(const Timing& t) const { return t.median_ms > 0 ? gflops / (t.median_ms / 1e3) : 0.0; }
};

/// Builds one model per variant (same weights), then times them interleaved
/// under InferenceMode on random input.
std::vector<BenchResult> run_benchmark(const BenchOptions& o);

}  // namespace omnidist::model

namespace omnidist::model {

/// Timing of the Depth-Anything-V2 baseline (model/depth_anything.hpp): one
/// forward at the network's input size, per precision, interleaved.
struct DepthBenchOptions {
  std::string arch = "vits";  ///< vits | vitb | vitl | vitg
  std::string weights;        ///< official state dict; "" = the model's own initial weights (timing only)
  torch::Device device = torch::kCPU;
  int width = 518, height = 518;  ///< network input, multiples of 14 (eval/depth_distance.hpp depth_anything_input_size)
  int batch = 1;
  int iters = 10;
  int warmup = 2;
  std::vector<Precision> precisions{Precision::kFP32};
};

struct DepthBenchResult {
  Precision precision = Precision::kFP32;
  double gflops = 0;  ///< per batch, analytic estimate (DepthAnything::gflops · batch)
  Timing forward;
  double gflop_per_s() const { return forward.median_ms > 0 ? gflops / (forward.median_ms / 1e3) : 0.0; }
};

std::vector<DepthBenchResult> run_depth_benchmark(const DepthBenchOptions& o);

}  // namespace omnidist::model
