#include "omnidist/model/checkpoint_model.hpp"

#include "omnidist/core/config_ranges.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/checkpoint_slim.hpp"
#include "omnidist/model/yolo_config.hpp"

namespace omnidist::model {

CheckpointModel rebuild_checkpoint_model(const Checkpoint& c, const std::string& source,
                                         const std::vector<std::string>& overrides) {
  if (c.config_yaml.empty())
    throw InputError(source, 0, "checkpoint holds no config (not an omnidist training checkpoint)");
  CheckpointModel cm;
  // Defaults first, so that a checkpoint written before a new option existed still loads.
  cm.cfg = Config(merge_yaml(Config::defaults().root(), Config::from_string(c.config_yaml, source).root()));
  const Config here = Config::defaults();
  for (const char* k : {"threads", "log_level"}) cm.cfg.set(k, YAML::Clone(here.root()[k]));
  for (const auto& o : overrides) cm.cfg.apply_override(o);
  check_config_ranges(cm.cfg);  // the saved config and the overrides, as Config::load checks a file
  cm.names = checkpoint_names(c);
  if (auto it = c.strings.find(kDistanceCalibrationKey); it != c.strings.end()) cm.distance_calibration = it->second;
  if (auto it = c.strings.find(kInt8CalibrationKey); it != c.strings.end()) cm.int8_calibration = it->second;
  cm.nc = cm.cfg.get<int>("model.nc");
  cm.d_max = cm.cfg.get<double>("model.d_max");
  if (cm.nc <= 0 || !(cm.d_max > 0))
    throw InputError(source, 0, "checkpoint config lacks the resolved model.nc / model.d_max");
  cm.model = Yolo(yolo_options_from_config(cm.cfg, cm.nc, cm.d_max));
  load_model_state(*cm.model, c, /*use_ema=*/!c.ema.empty());
  cm.model->eval();
  return cm;
}

}  // namespace omnidist::model
