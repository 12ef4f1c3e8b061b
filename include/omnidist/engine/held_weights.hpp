#pragma once
// train.trainable: which weights a run trains. `all` trains every weight
// (YOLOv7). `new` trains only what model.weights left at init and holds the
// rest at the file's values: fine-tuning a trained model into a head with
// more outputs (a distance interval, a camera height) keeps the detector and
// its distances exactly while the new outputs learn. The held part runs as at
// inference: BatchNorm layers whose weights are all held are in eval mode, so
// their running statistics stay and the new rows learn from the very features
// the deployed model computes. `auto` is `new` when the file is an OmniDist
// checkpoint that set every tensor and left only extra head rows at init
// (the fine-tune case), else `all`.
//
// Why not simply train everything: a trained model restarted on the schedule
// from lr0 with fresh optimizer moments loses what it learnt in its first
// epoch (docs/training.md "Fine-tuning a trained model").
#include <map>
#include <memory>
#include <string>

#include <torch/torch.h>

namespace omnidist::model {
struct Checkpoint;
struct ImportReport;
}  // namespace omnidist::model

namespace omnidist::engine {

enum class Trainable { kAll, kNew };

/// train.trainable (auto | all | new) against what model.weights set (`rep`,
/// null without model.weights). ConfigError naming train.trainable for an
/// unknown value, and for `new` with nothing held or nothing to train.
Trainable resolve_trainable(const std::string& asked, const model::ImportReport* rep);
const char* trainable_name(Trainable t);

/// The elements model.weights set, held at their values after every optimizer step.
class HeldWeights {
 public:
  HeldWeights() = default;
  /// Masks from the import: loaded tensors held whole, partially loaded ones
  /// by their shared rows, missing and mismatched ones trained.
  explicit HeldWeights(const model::ImportReport& rep);
  /// Takes the values to hold from `model` (once, when training starts: after
  /// a resume has loaded them).
  void capture(torch::nn::Module& model);
  bool captured() const { return !values_.empty(); }
  /// BatchNorm layers whose weight and bias are held whole: eval mode (after model->train()).
  void set_modes(torch::nn::Module& model) const;
  /// Writes the held values back (after the optimizer step, before the
  /// low-precision copy pulls the masters and the EMA updates).
  void restore(torch::nn::Module& model) const;
  /// The masks, into a training checkpoint (so that --resume holds the same
  /// elements without model.weights' file), and back: null when `c` has none.
  void save(model::Checkpoint& c) const;
  static std::unique_ptr<HeldWeights> from_checkpoint(const model::Checkpoint& c);
  /// "held N of M weights (K tensors in part)": for the log.
  std::string summary(torch::nn::Module& model) const;

 private:
  std::map<std::string, torch::Tensor> masks_;  ///< key → true where held; undefined: held whole
  std::map<std::string, torch::Tensor> values_;
};

}  // namespace omnidist::engine
