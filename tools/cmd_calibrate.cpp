// `omnidist calibrate`; `omnidist calibrate --help` lists the flags declared below, then kMore.
#include <spdlog/spdlog.h>

#include "cli.hpp"
#include "omnidist/engine/distance_calibration.hpp"

namespace {

using namespace omnidist;

int run_calibrate(cli::Args& a) {
  std::string weights, data, split;
  a.option("--weights", weights, "checkpoint of a model with a distance-scale head (model.distance_uncertainty)")->required();
  a.option("--data", data, "dataset.yaml (default: the checkpoint's)");
  a.option("--split", split, "split to calibrate on (default: the checkpoint's data.val_split)");
  a.operands();  // key=value overrides (device, eval.*)
  a.parse();
  engine::calibrate_checkpoint(weights, data, split, a.overrides());  // logs the quantiles (and a too-small split)
  return 0;
}

const char* const kMore = R"(
Split-conformal calibration of the distance intervals (docs/metrics.md
"Distance intervals"): the model's normalised residuals |y - mu| / b on the
split's matched detections give the interval half-width q(level) * b at any
level. Training does this on the validation split when it ends; run it again
to calibrate on another rig's data. The result goes into the checkpoint, and
from there into eval, detect, track and exported ONNX files.
eval.interval_groups=distance calibrates each bin of the predicted distance
(eval.distance_bins) on its own pairs (Mondrian conformal): coverage then
holds within each bin of the estimate, not only over all objects.
)";
}  // namespace

OD_COMMAND(calibrate, "calibrate the distance intervals of a checkpoint on a split (split conformal)", kMore,
           run_calibrate);
