// `omnidist ablate`; its usage text (kUsage, below) is what `omnidist ablate --help` prints.
#include <spdlog/spdlog.h>

#include <cstdio>

#include "cli.hpp"
#include "omnidist/core/config.hpp"
#include "omnidist/core/runtime.hpp"
#include "omnidist/engine/ablation.hpp"
#include "omnidist/report/report_writer.hpp"

namespace {

int run_ablate(omnidist::cli::Args& a) {
  using namespace omnidist;
  const std::string cfg_path = a.require("config");
  engine::AblationOptions o;
  o.only = a.get("only");
  o.reeval = a.flag("force");  // redo evaluations and speed tests
  const auto precision = a.opt("precision");
  a.finish();
  std::vector<std::string> file_ov, train_ov;
  for (const auto& ov : a.overrides()) {
    if (cli::Args::is_runtime_override(ov)) file_ov.push_back(ov);  // --threads: the ablation and every run
    (ov.rfind("ablation.", 0) == 0 ? file_ov : train_ov).push_back(ov);
  }
  const Config cfg = Config::load(cfg_path, file_ov);
  apply_runtime(cfg);
  seed_everything(static_cast<uint64_t>(cfg.get<int>("seed")));
  auto plan = engine::AblationPlan::from_config(cfg, train_ov);
  if (precision) plan.speed_precision = *precision;
  const auto res = engine::run_ablation(plan, o);
  spdlog::info("ablation {}: trained {}, already done {}, failed {}; manifest {}", plan.name, res.trained.size(),
               res.skipped.size(), res.failed.size(), res.manifest);
  for (const auto& f : res.failed) std::fprintf(stderr, "failed: %s\n", f.c_str());
  for (const auto& f : report::write_ablation_report(res.out, {})) spdlog::info("wrote {}", f);
  return res.failed.empty() ? 0 : 1;
}

const char* const kUsage = R"(omnidist ablate --config configs/ablations/<preset>.yaml [--only NAME] [--force] [--precision P] [key=value ...]
Trains what is missing, evaluates everything, scores the baselines, writes
<out>/ablation.json and then the report (<out>/report). `ablation.*`
overrides change the ablation file; any other key=value is added to every
variant's training config (e.g. train.epochs=2). --precision (auto | fp32 |
bf16) is the speed test's (ablation.speed.precision; auto = bf16 where native).
)";
}  // namespace

OD_COMMAND(ablate, "run the paper's ablation from configs/ablations/<preset>.yaml (train, evaluate, baselines, speed)", kUsage,
           run_ablate);
