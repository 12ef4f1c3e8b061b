#include "omnidist/engine/checkpoint_loading.hpp"

#include <spdlog/spdlog.h>

#include <filesystem>

#include "omnidist/core/error.hpp"
#include "omnidist/engine/config_paths.hpp"
#include "omnidist/engine/int8_calibration.hpp"
#include "omnidist/engine/run_inputs.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/fused_conv.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::engine {
namespace fs = std::filesystem;

LoadedModel load_model_checkpoint(const std::string& path, c10::Device device, bool fuse,
                                  const std::vector<std::string>& overrides) {
  const model::Checkpoint c = model::load_checkpoint(path);
  LoadedModel lm = model::rebuild_checkpoint_model(c, path, overrides);
  // Older runs saved paths relative to where training ran: try the working
  // directory, then the checkpoint's folder and its parents (<root>/runs/<name>/).
  const fs::path dir = fs::absolute(path).parent_path();
  absolutize_paths(lm.cfg, {"", dir.string(), dir.parent_path().string(), dir.parent_path().parent_path().string()});
  if (fuse) lm.model->fuse();
  lm.model->to(device);
  model::compat::module_to_channels_last(*lm.model);  // inputs go in channels-last too (docs/architecture.md, conventions)
  // Low precision for inference: the fused channels-last model cast to bf16
  // is faster than autocast on fp32 weights (docs/performance.md).
  const RunInputs in = RunInputs::from_config(lm.cfg);
  const auto prec = model::choose_precision(in.precision, device, "inference");
  if (prec == model::Precision::kINT8) {
    if (!fuse) throw Error("precision int8 runs fused models only (detect.fuse: true)");
    prepare_int8(lm, path);
  } else if (prec != model::Precision::kFP32) {
    const int stem = in.fp32_stem;
    model::set_compute_dtype(*lm.model, model::to_dtype(prec), stem);
    spdlog::info("{} inference: the first {} layer(s) (precision_fp32_stem) and the output layers stay fp32",
                 model::precision_name(prec), stem);
  }
  if (fuse && device.is_cpu()) spdlog::info("{}", model::fused_conv_status());
  return lm;
}

}  // namespace omnidist::engine
