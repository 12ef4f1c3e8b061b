// `omnidist eval`; its usage text (kUsage, below) is what `omnidist eval --help` prints.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli.hpp"
#include "omnidist/engine/eval_command.hpp"
#include "omnidist/eval/console_table.hpp"

namespace {

using namespace omnidist;

void print_summary(const eval::MetricsReport& r) {
  const auto& m = r.overall;
  std::printf("%-12s %8s %8s %8s %10s %9s %9s %9s %8s\n", "", "P", "R", "mAP@.5", "mAP@.5:.95", "Abs.Err", "W.Err",
              "CW.Abs", "matched");
  auto row = [](const std::string& name, const eval::Metrics& m) {
    std::printf("%-12s %8.4f %8.4f %8.4f %10.4f %9.3f %9.4f %9.3f %8ld\n", name.c_str(), m.precision, m.recall,
                m.map50, m.map50_95, m.distance.abs_err, m.distance.w_err, m.distance.cw_abs_err,
                m.distance.n_matched);
  };
  row("all", m);
  for (const auto& [g, gm] : r.groups) row(g, gm);
  std::printf("\n%s\n", eval::class_table(m).c_str());
  if (!m.per_bin.empty()) {
    std::printf("\n%-12s %9s %9s %9s %8s %8s\n", "bin (m)", "Abs.Err", "W.Err", "CW.Abs", "matched", "gt");
    for (const auto& b : m.per_bin)
      std::printf("%-12s %9.3f %9.4f %9.3f %8ld %8ld\n", b.label.c_str(), b.distance.abs_err, b.distance.w_err,
                  b.distance.cw_abs_err, b.distance.n_matched, b.distance.n_gt);
  }
}

int run_eval(cli::Args& a) {
  const auto weights = a.opt("weights");
  const auto preds_path = a.opt("predictions");
  const std::string data_flag = a.get("data");
  const std::string split_flag = a.get("split");
  const std::string out_flag = a.get("out");
  const std::string cfg_path = a.get("config");
  const auto distance = a.opt("distance");
  const auto shift = a.opt("shift-pp");
  const auto group_by = a.opt("group-by");
  const bool no_fuse = a.flag("no-fuse");
  const auto precision = a.opt("precision");
  a.finish();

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
  if (shift) r.overrides.push_back("eval.shift_pp=" + *shift);
  if (group_by) r.overrides.push_back("eval.group_by=" + *group_by);
  if (precision) r.overrides.push_back("precision=" + *precision);
  const engine::EvalOutcome o = engine::run_eval(r);
  print_summary(o.report);
  spdlog::info("wrote {} (+ per_image.csv and plots)", o.metrics_path);
  return 0;
}

const char* const kUsage = R"(omnidist eval --weights CKPT [--data DATASET.yaml] [--split SPLIT] [--out DIR]
              [--distance learned|geometric|depth-model] [--shift-pp PX] [--group-by condition]
              [--precision auto|fp32|bf16|fp16] [key=value ...]
omnidist eval --predictions P.jsonl --data DATASET.yaml [--split SPLIT] [--out DIR] [--config EXP.yaml]
              [--distance ...] [--group-by condition] [key=value ...]
omnidist val ...   the same command under the name YOLO users know
Flags that set config keys: --distance = eval.distance, --shift-pp = eval.shift_pp,
--group-by = eval.group_by (key=value works too, e.g. eval.conf=0.25 eval.iou=0.6).
Prints the overall, per-group, per-bin and per-class rows; writes metrics.json,
per_image.csv and the plots (PR, P/R/F1-confidence, confusion matrix, distance
scatter / error histogram / bins) to --out (default: next to the weights).
)";
}  // namespace

OD_COMMAND(eval, "score a checkpoint (--weights) or a predictions file (--predictions) on a dataset split", kUsage, run_eval);
OD_COMMAND(val, "alias of eval (as in YOLOv5/v8)", kUsage, run_eval);
