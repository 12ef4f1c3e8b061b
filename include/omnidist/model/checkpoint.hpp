#pragma once
// Our checkpoint: model state, optional EMA state, optional optimizer state,
// epoch, the resolved config as YAML text, and named extras for the trainer
// (RNG state, scheduler, iteration, best fitness ...). Stored as one pickled
// dict (torch::pickle_save, readable by Python's torch.load), written
// atomically (tmp + rename).
//
//   Checkpoint c;
//   c.model = state_dict(*net);
//   c.epoch = 3;
//   c.optimizer = serialize_optimizer(sgd);
//   save_checkpoint("runs/x/last.ckpt", c);
#include <torch/torch.h>

#include <map>
#include <string>

namespace omnidist::model {

/// Parameters and buffers by dotted name (sorted), detached.
using StateDict = std::map<std::string, torch::Tensor>;

StateDict state_dict(const torch::nn::Module& m);
/// Strict load: the key sets and shapes must agree, else omnidist::Error
/// naming the first missing / unexpected keys and differing shapes. Values
/// are copied into the module's tensors (keeping its device, dtype, layout).
void load_state_dict(torch::nn::Module& m, const StateDict& sd);
/// "" when `sd` fits `m` exactly, else the description load_state_dict throws.
std::string state_dict_difference(const torch::nn::Module& m, const StateDict& sd);

struct Checkpoint {
  StateDict model;
  StateDict ema;              ///< empty: none
  std::string optimizer;      ///< serialize_optimizer() bytes; empty: none
  int64_t epoch = -1;
  std::string config_yaml;    ///< the resolved config
  std::map<std::string, torch::Tensor> tensors;  ///< trainer extras (RNG state, ...)
  std::map<std::string, std::string> strings;    ///< trainer extras (scheduler, ...)
  std::map<std::string, double> scalars;         ///< trainer extras (best fitness, iteration)
};

/// Format tag stored under "format"; load_checkpoint refuses other files.
inline constexpr const char* kCheckpointFormat = "omnidist-checkpoint-v1";

/// `strings` key of the distance-interval calibration (JSON, eval/distance_interval.hpp).
inline constexpr const char* kDistanceCalibrationKey = "distance_calibration";
/// `strings` key of the int8 activation calibration (JSON, model/quantization.hpp).
inline constexpr const char* kInt8CalibrationKey = "int8_calibration";

void save_checkpoint(const std::string& path, const Checkpoint& c);
Checkpoint load_checkpoint(const std::string& path);
/// True when the pickled dict `v` is one of our checkpoints.
bool is_checkpoint(const c10::IValue& v);
Checkpoint checkpoint_from_ivalue(const c10::IValue& v, const std::string& source);

/// Loads `c.model` (or `c.ema` when `use_ema` and present) into `m`, strictly:
/// a checkpoint of another architecture fails naming the first differing keys.
void load_model_state(torch::nn::Module& m, const Checkpoint& c, bool use_ema = false);

/// torch::optim state as bytes (torch::serialize archive) and back.
std::string serialize_optimizer(const torch::optim::Optimizer& opt);
void deserialize_optimizer(torch::optim::Optimizer& opt, const std::string& bytes);

/// omnidist::InputError naming `source` and `what` when `t`, as a torch.save
/// file described it, reads outside its storage (model/view_extent.hpp):
/// LibTorch's unpickler sets storage, offset, sizes and strides unchecked.
void check_tensor_view(const torch::Tensor& t, const std::string& what, const std::string& source);

/// Reads a whole file; omnidist::InputError naming it on failure.
std::vector<char> read_bytes(const std::string& path);

}  // namespace omnidist::model
