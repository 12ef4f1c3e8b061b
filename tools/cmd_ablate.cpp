// `omnidist ablate`; `omnidist ablate --help` lists the flags declared below, then kMore.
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
  std::string cfg_path;
  a.option("--config", cfg_path, "the ablation file (configs/ablations/<preset>.yaml)")->required();
  engine::AblationOptions o;
  a.option("--only", o.only, "run only the variant or baseline of this name");
  a.flag("--force", o.reeval, "redo evaluations and speed tests");
  std::optional<std::string> precision;
  a.option("--precision", precision, "the speed test's: auto (bf16 where native) | fp32 | bf16 | int8; sets ablation.speed.precision");
  a.operands("overrides", "ablation.* changes the ablation file; any other key=value every variant's training config");
  a.parse();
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

const char* const kMore = R"(
Trains what is missing, evaluates everything, scores the baselines, writes
<out>/ablation.json and then the report (<out>/report). `ablation.*`
overrides change the ablation file; any other key=value is added to every
variant's training config (e.g. train.epochs=2).
)";
}  // namespace

OD_COMMAND(ablate, "run the paper's ablation from configs/ablations/<preset>.yaml (train, evaluate, baselines, speed)", kMore,
           run_ablate);
