// `omnidist bench`; `omnidist bench --help` lists the flags declared below, then kMore.
#include "cli.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/bench_command.hpp"

namespace {

int run_bench(omnidist::cli::Args& a) {
  omnidist::engine::BenchRequest r;  // its defaults are the flags' defaults
  auto& o = r.o;
  a.option("--model", o.cfg, "model YAML (configs/models/*.yaml)");
  a.option("--depth-model", r.depth_arch, "time Depth-Anything-V2 instead: vits | vitb | vitl | vitg");
  a.option("--depth-weights", r.depth_weights, "its official state dict (default: its initial weights; timing only)");
  a.option("--tracker", r.tracker_objects, "time the tracker alone on N moving objects per frame instead");
  a.option("--depth-input-size", r.depth_input, "its input_size (eval.depth_model.input_size): the --imgsz image's shorter side becomes this, a multiple of 14");
  a.option("--nc", o.nc, "number of classes");
  bool no_distance = false;
  a.flag("--no-distance", no_distance, "without the distance output");
  a.option("--imgsz", o.imgsz, "input size (square)");
  a.option("--batch", o.batch, "images per forward");
  a.option("--iters", o.iters, "timed iterations");
  a.option("--warmup", o.warmup, "untimed iterations first");
  a.flag("--fuse", r.fuse, "fuse Conv+BN and RepConv first");
  a.flag("--channels-last", r.channels_last, "channels-last memory format");
  a.option("--variants", r.variants, "all: unfused/fused x NCHW/channels-last, interleaved");
  a.option("--conf", r.conf, "NMS confidence threshold (the range of detect.conf)");
  a.option("--device", r.device, "cpu | cuda | cuda:N | auto (the config key device's values)");
  a.option("--precision", r.precisions, "fp32 | bf16 | fp16 | int8 | bf16-autocast | auto, or a comma list");
  a.flag("--autocast", r.autocast, "bf16 through CPU autocast on fp32 weights");
  a.option("--fp32-stem", o.fp32_stem, "bf16/fp16 model cast: leading layers kept fp32 (precision_fp32_stem)");
  a.option("--int8-fp32-stem", o.int8_fp32_stem, "int8: leading layers kept fp32 (quant.fp32_stem)");
  a.flag("--train", o.train, "time a training step (forward, forward + backward) instead");
  a.flag("--train-copy", r.train_copy, "time a whole training step: fp32, and the bf16 copy with fp32 / bf16 BatchNorm");
  a.option("--fused-act", r.fused_act, "fused models: conv+activation as one oneDNN primitive: on | off | both");
  a.option("--profile", o.profile_dir, "write one profiled forward per variant as DIR/<variant>.json");
  a.parse();
  o.distance = !no_distance;
  // bench reads no config: a stray positional or key=value would be silently ignored.
  if (!a.positionals().empty() || !a.user_overrides().empty())
    throw omnidist::Error("bench: unexpected argument '" +
                          (a.positionals().empty() ? a.user_overrides()[0] : a.positionals()[0]) +
                          "' (bench takes only --flags; see omnidist bench --help)");
  omnidist::engine::run_bench(r);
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
`--train-copy` times a whole training step (forward, surrogate loss,
backward, SGD) of the fp32 model against the trainer's bf16 copy with fp32
BatchNorm and with bf16 BatchNorm, interleaved round by round (--iters
rounds): the measurement behind train.precision_mode's copy.
`--tracker 100` times the tracker alone (ByteTracker::update with 100 moving
objects a frame; at least 50 frames) to compare with the detector's time.
`--fused-act both` times each fused variant with the conv + activation as one
oneDNN primitive (the default where built) and as separate LibTorch ops.
)";
}  // namespace

OD_COMMAND(bench, "time a model's forward pass (and + NMS) at a given size", kMore, run_bench);
