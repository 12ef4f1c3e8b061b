#pragma once
// Low-precision training on a working copy of the model, fp32 masters kept
// (`train.precision: bf16` with `train.precision_mode: copy`, the CPU default).
//
// Why: CPU autocast re-casts every fp32 weight to bf16 on every forward and
// casts the gradients back in the backward, and runs everything that is not a
// convolution or a matrix product (LeakyReLU, concat, maxpool: a third of the
// step) in fp32: on yolov7-tiny 320 px batch 8 it made a step only ~1.1×
// faster than fp32. A model cast to bf16 runs the whole network in bf16
// (~1.9× for forward + backward). This class gives training that speed while
// everything that must be exact stays fp32:
//
//   master (fp32) ── pull_weights() ──▶ working copy (bf16): forward + backward
//       ▲                                          │
//       └──────── accumulate_grads() ◀─────────────┘ (gradients cast to fp32)
//
// The optimizer, the EMA, gradient clipping, DDP averaging, the GradScaler
// and the checkpoint only ever see the masters; the copy is a function of
// them (re-derived when a run resumes), so resume stays bit-exact. The loss
// and the target assignment run in fp32: Yolo::forward casts the head's
// outputs to fp32 whatever the network computed in.
//
// BatchNorm stays fp32 in the copy (weights, biases, and the running
// statistics, which are shared with the masters: the copy's forward updates
// the masters' statistics in place). bf16 running statistics would round
// away the 3 % momentum update (bf16 keeps 8 significant bits, ~0.4 %) and
// drift. Nor is fp32 BN slower: LibTorch 1.13's CPU batch norm takes a bf16
// input with fp32 parameters (mixed type) and returns bf16, and a whole step
// with it timed at least as fast as an all-bf16 copy (docs/performance.md,
// "BatchNorm in the bf16 copy"; `omnidist bench --train-copy`).
#include <torch/torch.h>

#include <memory>
#include <utility>
#include <vector>

#include "omnidist/engine/train_settings.hpp"
#include "omnidist/model/precision.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::engine {

struct LowPrecisionCopyOptions {
  torch::Dtype dtype = torch::kBFloat16;  ///< bf16 (CPU, CUDA) or fp16 (CUDA, with the GradScaler)
  /// BatchNorm parameters and running statistics in fp32 (statistics shared
  /// with the masters). false: BN in `dtype` too, statistics copied back to
  /// the masters after each backward (the measured alternative).
  bool batchnorm_fp32 = true;
};

class LowPrecisionCopy {
 public:
  /// Clones `master` (which must already be on its device, in its memory
  /// format and train/eval modes) and casts the clone to `o.dtype`.
  explicit LowPrecisionCopy(model::Yolo master, LowPrecisionCopyOptions o = {});

  /// The model to run forward and backward on.
  model::Yolo& working() { return copy_; }
  const LowPrecisionCopyOptions& options() const { return o_; }

  /// After each backward: the copy's gradients, cast to fp32, are added to
  /// the masters' .grad (so gradient accumulation over micro-batches sums in
  /// fp32), and the copy's are cleared. Without BN in fp32, the copy's BN
  /// statistics are also written back to the masters here.
  void accumulate_grads();
  /// After each optimizer step: the masters' weights, rounded to the copy's
  /// dtype, into the copy (LibTorch's optimizers write through .data(), which
  /// leaves the version counters as they were).
  void pull_weights();
  /// Before each forward: every master tensor changed in place since it was
  /// last copied (its version counter moved: a hook, a restore), into the
  /// copy. With pull_weights the copy computes with the masters as they are,
  /// whoever changed them.
  void sync_weights();
  /// Train/eval flags of every submodule as the masters' (train.freeze_bn).
  void sync_modes();

 private:
  model::Yolo master_{nullptr}, copy_{nullptr};
  LowPrecisionCopyOptions o_;
  struct Pair {
    torch::Tensor master, copy;
    int64_t synced = -1;  ///< the master's version counter when last copied
  };
  std::vector<Pair> params_;
  std::vector<Pair> bn_buffers_;  ///< unshared only (batchnorm_fp32 false)
};

/// The trainer's entry point: `precision` (train.precision, resolved: fp32,
/// bf16, fp16) and `mode` (train.precision_mode, TrainSettings'; auto = copy
/// on the CPU, autocast on CUDA) → a copy of `master`, or nullptr when the
/// step runs on the masters (fp32, or autocast); `announce` logs the choice
/// at info level (else debug).
std::unique_ptr<LowPrecisionCopy> make_low_precision_copy(model::Precision precision, PrecisionMode mode,
                                                          model::Yolo master, const torch::Device& device,
                                                          bool announce = false);

}  // namespace omnidist::engine
