#pragma once
// The principal-point shift of the robustness study (eval.shift_pp): images
// moved along x before inference, as a camera whose optical centre moved.
#include <torch/types.h>

#include <opencv2/core.hpp>

namespace omnidist::engine {

/// Shift images [B, 3, H, W] by dx network pixels along x (fractional: linear
/// blend); vacated columns take the letterbox grey 114.
torch::Tensor shift_images_x(const torch::Tensor& images, double dx);
/// The same for a BGR image (original pixels), border grey 114.
cv::Mat shift_image_x(const cv::Mat& bgr, double dx);

}  // namespace omnidist::engine
