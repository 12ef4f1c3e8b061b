#pragma once
// int8 inference of a whole fused model (`precision: int8`): which
// convolutions run in int8, post-training calibration of their input scales,
// and switching the model to them (docs/performance.md "int8 inference").
//
// Every fused Conv / RepConv of the body runs in int8 except the first
// `fp32_stem` layers (default 1: layer 0 sees the raw image); the Detect,
// height and geometric-prior output layers are plain convolutions and stay
// fp32. Calibration runs the fp32 model twice over the images: once for each
// input's largest |x|, once for its |x| histogram, from which the clip is
// chosen (model/quantization.hpp). Tensors joined by a concatenation, a max
// pool or an upsampling share one scale (int8_scale_groups), so that the
// activations between int8 convolutions stay s8: a convolution whose every
// reader is an int8 convolution, or an s8 concatenation / pool / upsampling
// leading only to them, writes s8 at that scale (plan_int8_activations).
//
//   net->fuse();
//   auto cal = calibrate_int8(*net, images, {ClipMethod::kMse});
//   apply_int8(*net, cal, "best.ckpt");      // forward() now runs int8
#include <torch/torch.h>

#include <string>
#include <vector>

#include "omnidist/model/int8_conv.hpp"
#include "omnidist/model/quantization.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::model {

/// A convolution that runs in int8: its module name (state_dict style,
/// "model.3", "model.12.cv1"), layer index, slot and convolution.
struct Int8Site {
  std::string name;
  int layer = 0;
  Int8ConvSlot* slot = nullptr;
  torch::nn::Conv2dImpl* conv = nullptr;
};
/// The int8 convolutions of a fused model, in forward order of their layers.
std::vector<Int8Site> int8_sites(YoloImpl& m, int fp32_stem);

/// Leading layers int8 inference keeps in fp32 by default (quant.fp32_stem):
/// one, where bf16 keeps two (kDefaultFp32StemLayers). Layer 0 sees the raw
/// image; layer 1 reads a feature map, and with it in int8 yolov7-tiny at
/// 640 px runs 1.75-1.85x fp32 on AVX2 (1.63x with it fp32), Abs.Err within
/// 2.01 % on seven checkpoints (docs/performance.md "Speed of int8",
/// "Accuracy of int8").
inline constexpr int kDefaultInt8Fp32StemLayers = 1;

struct Int8CalibrationOptions {
  ClipMethod method = ClipMethod::kMse;
  double percentile = 99.99;
  int fp32_stem = kDefaultInt8Fp32StemLayers;  ///< leading layers left in fp32 (quant.fp32_stem)
  int bins = 2048;
};

/// Calibrates the fused fp32 model `m` on `images` (each [N, 3, H, W], fp32
/// in [0, 1], on m's device); `m` is left in fp32 and unchanged. The result
/// is deterministic: the same images give the same scales.
Int8Calibration calibrate_int8(YoloImpl& m, const std::vector<torch::Tensor>& images,
                               const Int8CalibrationOptions& o);

/// Sets every site's input scale from `c`; InputError naming `source` when
/// `c` was made for another model (a site without a scale, or a scale for
/// no site). Afterwards forward() runs those convolutions in int8.
void apply_int8(YoloImpl& m, const Int8Calibration& c, const std::string& source);
/// For each site, its scale group: sites whose inputs are joined by
/// concatenations, max pools and nearest upsamplings (the layers that pass
/// s8 codes on unchanged) share a group number (0, 1, ... in site order)
/// and calibration gives them one scale.
std::vector<int> int8_scale_groups(const YoloImpl& m, const std::vector<Int8Site>& sites);
/// Sets each int8 convolution's output scale: its group's scale where every
/// reader of its output is an int8 convolution with that input scale or a
/// concatenation / max pool / upsampling whose output is s8 in turn (and
/// not the camera-height head), else 0 (fp32 output). A calibration whose
/// scales differ within a group (one made before scales were shared) keeps
/// that group fp32. Returns the number of convolutions with s8 output; 0
/// where int8 is unavailable. apply_int8 calls it.
int plan_int8_activations(YoloImpl& m);
/// Number of convolutions set to write s8.
int int8_s8_output_count(const YoloImpl& m);
/// Back to fp32 everywhere.
void clear_int8(YoloImpl& m);
/// Number of convolutions set to int8 (0: an fp32 / bf16 model).
int int8_site_count(const YoloImpl& m);
/// "int8" for a model set to int8, else its compute dtype ("fp32", "bf16").
std::string inference_precision_name(const YoloImpl& m);

}  // namespace omnidist::model
