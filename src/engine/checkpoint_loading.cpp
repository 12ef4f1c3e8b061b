#include "omnidist/engine/checkpoint_loading.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/engine/run_checkpoint.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/checkpoint_slim.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/fused_conv.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/yolo_config.hpp"

namespace omnidist::engine {
namespace fs = std::filesystem;

LoadedModel load_model_checkpoint(const std::string& path, c10::Device device, bool fuse,
                                  const std::vector<std::string>& overrides) {
  const model::Checkpoint c = model::load_checkpoint(path);
  if (c.config_yaml.empty()) throw InputError(path, 0, "checkpoint holds no config (not an omnidist training checkpoint)");
  LoadedModel lm;
  // Defaults first, so that a checkpoint written before a new option existed still loads.
  lm.cfg = Config(merge_yaml(Config::defaults().root(), Config::from_string(c.config_yaml, path).root()));
  // Machine settings belong to this machine, not to the run that trained it.
  const Config here = Config::defaults();
  for (const char* k : {"threads", "log_level"}) lm.cfg.set(k, YAML::Clone(here.root()[k]));
  for (const auto& o : overrides) lm.cfg.apply_override(o);
  check_config_ranges(lm.cfg);  // the saved config and the overrides, as Config::load checks a file
  // Older runs saved paths relative to where training ran: try the working
  // directory, then the checkpoint's folder and its parents (<root>/runs/<name>/).
  const fs::path dir = fs::absolute(path).parent_path();
  absolutize_paths(lm.cfg, {"", dir.string(), dir.parent_path().string(), dir.parent_path().parent_path().string()});
  lm.names = model::checkpoint_names(c);
  lm.nc = lm.cfg.get<int>("model.nc");
  lm.d_max = lm.cfg.get<double>("model.d_max");
  if (lm.nc <= 0 || !(lm.d_max > 0))
    throw InputError(path, 0, "checkpoint config lacks the resolved model.nc / model.d_max");
  lm.model = model::Yolo(model::yolo_options_from_config(lm.cfg, lm.nc, lm.d_max));
  model::load_model_state(*lm.model, c, /*use_ema=*/!c.ema.empty());
  lm.model->eval();
  if (fuse) lm.model->fuse();
  lm.model->to(device);
  model::compat::module_to_channels_last(*lm.model);  // inputs go in channels-last too (docs/architecture.md, conventions)
  // Low precision for inference: the fused channels-last model cast to bf16
  // is faster than autocast on fp32 weights (docs/performance.md).
  const auto prec = model::choose_precision(lm.cfg.get<std::string>("precision"), device, "inference");
  if (prec != model::Precision::kFP32) {
    const int stem = lm.cfg.get<int>("precision_fp32_stem");
    model::set_compute_dtype(*lm.model, model::to_dtype(prec), stem);
    spdlog::info("{} inference: the first {} layer(s) (precision_fp32_stem) and the output layers stay fp32",
                 model::precision_name(prec), stem);
  }
  if (fuse && device.is_cpu()) spdlog::info("{}", model::fused_conv_status());
  return lm;
}

}  // namespace omnidist::engine
