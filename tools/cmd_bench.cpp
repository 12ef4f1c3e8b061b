// `omnidist bench`; `omnidist bench --help` lists the flags declared below, then kMore.
#include <cstdio>

#include "cli.hpp"
#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/device.hpp"
#include "omnidist/eval/depth_distance.hpp"
#include "omnidist/eval/nms.hpp"
#include "omnidist/model/benchmark.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/fused_conv.hpp"
#include "omnidist/track/tracker_benchmark.hpp"

namespace {

int bench_depth_model(const omnidist::model::BenchOptions& b, const std::string& arch, const std::string& weights,
                      int input_size, const std::string& precisions) {
  using namespace omnidist::model;
  if (input_size < 14) throw omnidist::Error("--depth-input-size: must be >= 14 (one patch), got " + std::to_string(input_size));
  DepthBenchOptions o;
  o.arch = arch;
  o.weights = weights;
  o.device = b.device;
  std::tie(o.width, o.height) = omnidist::eval::depth_anything_input_size(b.imgsz, b.imgsz, input_size);
  o.batch = b.batch;
  o.iters = b.iters;
  o.warmup = b.warmup;
  o.precisions.clear();
  for (const auto& p : split_precisions(precisions)) {
    const auto choice = resolve_precision(p, precision_target(o.device));
    if (choice.precision == Precision::kINT8) throw omnidist::Error("--precision int8 is for the detector, not the depth model");
    std::printf("precision %s\n", choice.reason.c_str());
    o.precisions.push_back(choice.precision);
  }
  const auto results = run_depth_benchmark(o);
  std::printf("depth model Depth-Anything-V2 %s%s  image %dx%d → input %dx%d  batch %d  device %s  threads %d  iters %d (+%d warm-up)\n",
              arch.c_str(), weights.empty() ? " (initial weights)" : "", b.imgsz, b.imgsz, o.width, o.height, o.batch,
              o.device.str().c_str(), at::get_num_threads(), o.iters, o.warmup);
  for (const auto& r : results) {
    std::printf("[%s]  GFLOPs/batch %.1f\n", precision_name(r.precision), r.gflops);
    std::printf("  forward      %s  FPS %.2f  GFLOP/s %.1f\n", format_timing(r.forward).c_str(), r.forward.fps(o.batch),
                r.gflop_per_s());
  }
  return 0;
}

int run_bench(omnidist::cli::Args& a) {
  using namespace omnidist::model;
  BenchOptions o;  // its defaults are the flags' defaults
  a.option("--model", o.cfg, "model YAML (configs/models/*.yaml)");
  std::string depth_arch, depth_weights;
  int depth_input = 518;
  a.option("--depth-model", depth_arch, "time Depth-Anything-V2 instead: vits | vitb | vitl | vitg");
  a.option("--depth-weights", depth_weights, "its official state dict (default: its initial weights; timing only)");
  int tracker_objects = -1;
  a.option("--tracker", tracker_objects, "time the tracker alone on N moving objects per frame instead");
  a.option("--depth-input-size", depth_input, "its input_size (eval.depth_model.input_size): the --imgsz image's shorter side becomes this, a multiple of 14");
  a.option("--nc", o.nc, "number of classes");
  bool no_distance = false, fuse = false, cl = false, autocast = false;
  a.flag("--no-distance", no_distance, "without the distance output");
  a.option("--imgsz", o.imgsz, "input size (square)");
  a.option("--batch", o.batch, "images per forward");
  a.option("--iters", o.iters, "timed iterations");
  a.option("--warmup", o.warmup, "untimed iterations first");
  a.flag("--fuse", fuse, "fuse Conv+BN and RepConv first");
  a.flag("--channels-last", cl, "channels-last memory format");
  std::string variants, precisions = "fp32";
  a.option("--variants", variants, "all: unfused/fused x NCHW/channels-last, interleaved");
  double conf = 0.25;
  a.option("--conf", conf, "NMS confidence threshold (the range of detect.conf)");
  std::string device = "cpu";
  a.option("--device", device, "cpu | cuda | cuda:N | auto (the config key device's values)");
  a.option("--precision", precisions, "fp32 | bf16 | fp16 | int8 | bf16-autocast | auto, or a comma list");
  a.flag("--autocast", autocast, "bf16 through CPU autocast on fp32 weights");
  a.option("--fp32-stem", o.fp32_stem, "bf16/fp16 model cast: leading layers kept fp32 (precision_fp32_stem)");
  a.option("--int8-fp32-stem", o.int8_fp32_stem, "int8: leading layers kept fp32 (quant.fp32_stem)");
  a.flag("--train", o.train, "time a training step (forward, forward + backward) instead");
  std::string fused_act = "on";
  a.option("--fused-act", fused_act, "fused models: conv+activation as one oneDNN primitive: on | off | both");
  a.option("--profile", o.profile_dir, "write one profiled forward per variant as DIR/<variant>.json");
  a.parse();
  o.distance = !no_distance;
  o.device = omnidist::engine::device_from_string(device);
  omnidist::check_range("detect.conf", conf);
  // bench reads no config: a stray positional or key=value would be silently ignored.
  if (!a.positionals().empty() || !a.user_overrides().empty())
    throw omnidist::Error("bench: unexpected argument '" +
                          (a.positionals().empty() ? a.user_overrides()[0] : a.positionals()[0]) +
                          "' (bench takes only --flags; see omnidist bench --help)");
  if (tracker_objects >= 0) {
    const auto r = omnidist::track::bench_tracker(tracker_objects, std::max(o.iters, 50), o.warmup);
    std::printf("tracker: %d objects per frame, %d frames (+%d warm-up), %.1f tracks out per frame\n", r.objects,
                r.frames, o.warmup, r.mean_tracks);
    std::printf("  update       %s  per frame\n", format_timing(r.per_frame).c_str());
    return 0;
  }
  if (o.cfg.empty() == depth_arch.empty())
    throw omnidist::Error("bench: give --model (a detector) or --depth-model (Depth-Anything-V2)");
  if (!depth_arch.empty()) return bench_depth_model(o, depth_arch, depth_weights, depth_input, precisions);
  if (variants == "all")
    o.variants = {{false, false}, {true, false}, {false, true}, {true, true}};
  else if (variants.empty())
    o.variants = {{fuse, cl}};
  else
    throw omnidist::Error("--variants: expected 'all', got '" + variants + "'");
  // --precision fp32,bf16: every variant in each precision, interleaved.
  std::vector<BenchVariant> vs;
  for (auto p : split_precisions(precisions)) {
    // "bf16-autocast": this precision through autocast on fp32 weights.
    const std::string suffix = "-autocast";
    const bool ac = autocast || (p.size() > suffix.size() && p.compare(p.size() - suffix.size(), suffix.size(), suffix) == 0);
    if (p.size() > suffix.size() && p.compare(p.size() - suffix.size(), suffix.size(), suffix) == 0)
      p.resize(p.size() - suffix.size());
    const auto choice = resolve_precision(p, precision_target(o.device));
    std::printf("precision %s%s\n", choice.reason.c_str(), ac ? " (autocast)" : "");
    for (auto v : o.variants) {
      if (choice.precision == Precision::kINT8 && !v.fuse) continue;  // int8 runs fused models only
      v.precision = choice.precision;
      v.autocast = ac;
      vs.push_back(v);
    }
  }
  o.variants = vs;
  if (fused_act != "on" && fused_act != "off" && fused_act != "both")
    throw omnidist::Error("--fused-act: expected on, off or both, got '" + fused_act + "'");
  vs.clear();  // each fused variant with the primitive (on), with separate ops (off), or both
  for (auto v : o.variants) {
    if (fused_act != "off" || !v.fuse) vs.push_back(v);
    if (fused_act != "on" && v.fuse) {
      v.fused_act = false;
      vs.push_back(v);
    }
  }
  o.variants = vs;
  std::printf("%s\n", fused_conv_status().c_str());
  const auto nms = omnidist::eval::NmsOptions().conf_thres(conf);
  o.postprocess = [&](const torch::Tensor& d) { omnidist::eval::non_max_suppression(d, o.nc, nms); };

  auto results = run_benchmark(o);
  std::printf("model %s  nc %d  imgsz %d  batch %d  device %s  threads %d  iters %d (+%d warm-up)\n", o.cfg.c_str(),
              o.nc, o.imgsz, o.batch, o.device.str().c_str(), at::get_num_threads(), o.iters, o.warmup);
  for (const auto& r : results) {
    std::printf("[%s]  GFLOPs/batch %.2f\n", r.variant.name().c_str(), r.gflops);
    std::printf("  forward      %s  FPS %.2f  GFLOP/s %.1f\n", format_timing(r.forward).c_str(),
                r.forward.fps(o.batch), r.gflop_per_s(r.forward));
    std::printf("  %-12s %s  FPS %.2f  GFLOP/s %.1f\n", o.train ? "fwd+backward" : "forward+nms", format_timing(r.forward_post).c_str(),
                r.forward_post.fps(o.batch), r.gflop_per_s(r.forward_post));
  }
  return 0;
}

const char* const kMore = R"(
Median latency and FPS, forward only and forward + NMS, under InferenceMode.
`--variants all` times unfused/fused × NCHW/channels-last interleaved;
`--precision fp32,bf16` times each variant in each precision (bf16: the model
cast to bf16; with --autocast, fp32 weights under CPU autocast instead).
`--train` times a training step's forward and forward + backward (surrogate
loss, train mode, unfused) instead; images/s = batch / that time.
`--profile DIR` writes one profiled forward (+ NMS) per variant as a Chrome
trace (DIR/<variant>.json); `python3 bench/profile_summary.py DIR/*.json`.
`--depth-model vits` times the Depth-Anything-V2 baseline's forward instead
(the paper's Y7-DA2 row): an --imgsz square image as eval feeds it, its
shorter side at --depth-input-size (518, the official input_size), in each
--precision; add the detector's time from a --model run for the pipeline.
`--tracker 100` times the tracker alone (ByteTracker::update with 100 moving
objects a frame; at least 50 frames) to compare with the detector's time.
`--fused-act both` times each fused variant with the conv + activation as one
oneDNN primitive (the default where built) and as separate LibTorch ops.
)";
}  // namespace

OD_COMMAND(bench, "time a model's forward pass (and + NMS) at a given size", kMore, run_bench);
