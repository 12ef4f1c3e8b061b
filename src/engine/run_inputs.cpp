#include "omnidist/engine/run_inputs.hpp"

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/engine/device.hpp"

namespace omnidist::engine {

RunInputs RunInputs::from_config(const Config& cfg, const std::string& data_flag) {
  RunInputs in;
  in.dataset = data_flag.empty() ? cfg.get<std::string>("data.dataset", "") : data_flag;
  in.train_split = cfg.get<std::string>("data.train_split");
  in.val_split = cfg.get<std::string>("data.val_split");
  in.max_images = cfg.get<int>("data.max_images");
  in.device = cfg.get<std::string>("device");
  in.precision = cfg.get<std::string>("precision");
  in.fp32_stem = cfg.get<int>("precision_fp32_stem");
  return in;
}

c10::Device RunInputs::torch_device() const { return device_from_string(device); }

data::Dataset RunInputs::open_split(const std::string& split, const std::string& command) const {
  if (dataset.empty()) throw Error(command + ": --data DATASET.yaml is required");
  auto ds = data::Dataset::open(dataset, split);
  if (max_images > 0) ds.truncate(static_cast<size_t>(max_images));
  return ds;
}

}  // namespace omnidist::engine
