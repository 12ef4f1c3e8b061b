// `omnidist quantize`; `omnidist quantize --help` lists the flags declared below, then kMore.
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "omnidist/engine/int8_calibration.hpp"

namespace {

using namespace omnidist;

int run_quantize(cli::Args& a) {
  std::string weights, data, split, out;
  a.option("--weights", weights, "checkpoint to calibrate for int8 inference")->required();
  a.option("--data", data, "dataset.yaml (default: the checkpoint's)");
  a.option("--split", split, "split whose images calibrate (default: the checkpoint's data.train_split)");
  a.option("--out", out, "checkpoint to write (default: --weights, in place)");
  a.operands();  // key=value overrides (quant.*, device)
  a.parse();
  const auto cal = engine::quantize_checkpoint(weights, data, split, out, a.overrides());
  spdlog::info("calibrated {} convolutions on {} images ({}); run with precision=int8", cal.input_scales.size(),
               cal.images, cal.method);
  return 0;
}

const char* const kMore = R"(
Post-training int8 calibration (docs/performance.md "int8 inference"): the
fused fp32 model runs over quant.calib_images training images; each int8
convolution's input clip is chosen by quant.method (max, percentile or mse)
and stored in the checkpoint with the weights, so eval, detect, track, bench
and `export --format onnx --precision int8` need no data afterwards.
Weights are quantized per output channel when the model is loaded.

  omnidist quantize --weights runs/y7-d/best.ckpt
  omnidist eval --weights runs/y7-d/best.ckpt precision=int8
)";
}  // namespace

OD_COMMAND(quantize, "calibrate a checkpoint for int8 inference (activation scales, stored in it)", kMore,
           run_quantize);
