// `omnidist eval`; `omnidist eval --help` lists the flags declared below, then kMore.
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli.hpp"
#include "omnidist/engine/eval_command.hpp"

namespace {

using namespace omnidist;

int run_eval(cli::Args& a) {
  std::optional<std::string> weights, preds_path, distance, group_by, precision;
  std::optional<double> shift;
  std::optional<int> imgsz, batch;
  std::optional<std::string> device;
  std::string data_flag, split_flag, out_flag, cfg_path;
  bool no_fuse = false;
  a.option("--weights", weights, "checkpoint to score (its config, with key=value overrides)");
  a.option("--predictions", preds_path, "P.jsonl to score instead (docs/metrics.md)");
  a.option("--data", data_flag, "DATASET.yaml (default: the config's data.dataset)");
  a.option("--split", split_flag, "split to score (default: data.val_split; val for --predictions)");
  a.option("--out", out_flag, "output folder (default: next to the weights or the predictions)");
  a.option("--config", cfg_path, "EXP.yaml for --predictions (a checkpoint carries its config)");
  a.option("--distance", distance, "learned | geometric | depth-model (sets eval.distance)");
  a.option("--shift-pp", shift, "shift the calibration's principal point by PX (sets eval.shift_pp)");
  a.option("--group-by", group_by, "condition: rows per meta/<split>.csv condition (sets eval.group_by)");
  a.flag("--no-fuse", no_fuse, "keep Conv+BN unfused");
  a.option("--precision", precision, "auto | fp32 | bf16 | fp16 | int8 (sets precision)");
  a.option("--imgsz", imgsz, "sets data.imgsz")->group("Shortcuts");
  a.option("--batch", batch, "sets eval.batch")->group("Shortcuts");
  a.option("--device", device, "auto | cpu | cuda | cuda:N (sets device)")->group("Shortcuts");
  a.operands();
  a.parse();

  engine::EvalRequest r;
  r.weights = weights;
  r.predictions = preds_path;
  r.data = data_flag;
  r.split = split_flag;
  r.out = out_flag;
  r.config = cfg_path;
  r.fuse = !no_fuse;
  r.overrides = a.overrides();
  if (distance) r.overrides.push_back("eval.distance=" + *distance);
  if (shift) r.overrides.push_back(fmt::format("eval.shift_pp={}", *shift));
  if (group_by) r.overrides.push_back("eval.group_by=" + *group_by);
  if (precision) r.overrides.push_back("precision=" + *precision);
  if (imgsz) r.overrides.push_back(fmt::format("data.imgsz={}", *imgsz));
  if (batch) r.overrides.push_back(fmt::format("eval.batch={}", *batch));
  if (device) r.overrides.push_back("device=" + *device);
  const engine::EvalOutcome o = engine::run_eval(r);
  std::fputs(engine::eval_tables(o.report).c_str(), stdout);
  spdlog::info("wrote {} (+ per_image.csv and plots)", o.metrics_path);
  return 0;
}

const char* const kMore = R"(
omnidist eval --weights CKPT ...             score a checkpoint
omnidist eval --predictions P.jsonl --data DATASET.yaml ...   score a predictions file
omnidist val ...   the same command under the name YOLO users know
Any config key can be set as key=value too, e.g. eval.conf=0.25 eval.iou=0.6.
Prints the overall, per-group, per-bin and per-class rows; writes metrics.json,
per_image.csv and the plots (PR, P/R/F1-confidence, confusion matrix, distance
scatter / error histogram / bins) to --out (default: next to the weights).
)";
}  // namespace

OD_COMMAND(eval, "score a checkpoint (--weights) or a predictions file (--predictions) on a dataset split", kMore, run_eval);
OD_COMMAND(val, "alias of eval (as in YOLOv5/v8)", kMore, run_eval);
