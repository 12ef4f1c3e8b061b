#pragma once
// `omnidist bench`: the timing of a detector's forward pass (and + NMS, or a
// training step) in its variants and precisions, of the trainer's bf16 copy
// (engine/low_precision_copy.hpp) against fp32, of the Depth-Anything-V2
// baseline, or of the tracker alone; the results printed as a table.
//
//   BenchRequest r;  r.o.cfg = "configs/models/yolov7-tiny.yaml";  r.o.nc = 2;  r.precisions = "fp32,auto";
//   run_bench(r);
#include <string>

#include "omnidist/model/benchmark.hpp"

namespace omnidist::engine {

struct BenchRequest {
  model::BenchOptions o;          ///< the detector, size, batch, iterations, stems, --train, --profile
  std::string device = "cpu";     ///< cpu | cuda | cuda:N | auto
  bool fuse = false, channels_last = false;
  std::string variants;           ///< "all": unfused/fused × NCHW/channels-last; "": fuse × channels_last
  std::string precisions = "fp32";  ///< a comma list of fp32 | bf16 | fp16 | int8 | <p>-autocast | auto
  bool autocast = false;          ///< every low precision through autocast on fp32 weights
  std::string fused_act = "on";   ///< fused models: conv + activation as one primitive: on | off | both
  double conf = 0.25;             ///< NMS confidence threshold
  std::string depth_arch;         ///< vits | vitb | vitl | vitg: time Depth-Anything-V2 instead
  std::string depth_weights;      ///< its state dict ("" : its initial weights)
  int depth_input = 518;          ///< its input_size
  int tracker_objects = -1;       ///< >= 0: time the tracker alone on this many objects per frame
  /// Time a whole training step (forward, fp32 surrogate loss, backward,
  /// gradients onto the masters, SGD, weights back into the copy) on the fp32
  /// model, the bf16 copy with fp32 BatchNorm and with bf16 BatchNorm,
  /// interleaved: --iters rounds after --warmup.
  bool train_copy = false;
};

/// Runs what `r` names (tracker, depth model or detector) and prints its
/// table; Error naming the flag for a bad combination or value.
void run_bench(const BenchRequest& r);

}  // namespace omnidist::engine
