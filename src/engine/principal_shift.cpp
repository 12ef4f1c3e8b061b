#include "omnidist/engine/principal_shift.hpp"

#include <cmath>
#include <cstdlib>
#include <opencv2/imgproc.hpp>
#include <torch/torch.h>

namespace omnidist::engine {

torch::Tensor shift_images_x(const torch::Tensor& images, double dx) {
  if (dx == 0) return images;
  const int64_t W = images.size(-1);
  auto shift_int = [&](int64_t k) {
    auto out = torch::full_like(images, 114.0 / 255.0);
    if (std::llabs(k) >= W) return out;
    if (k >= 0)
      out.narrow(-1, k, W - k).copy_(images.narrow(-1, 0, W - k));
    else
      out.narrow(-1, 0, W + k).copy_(images.narrow(-1, -k, W + k));
    return out;
  };
  const double fl = std::floor(dx);
  const double f = dx - fl;
  auto a = shift_int(static_cast<int64_t>(fl));
  if (f < 1e-9) return a;
  return a * (1 - f) + shift_int(static_cast<int64_t>(fl) + 1) * f;
}

cv::Mat shift_image_x(const cv::Mat& bgr, double dx) {
  if (dx == 0) return bgr;
  cv::Mat out;
  const cv::Matx23d M(1, 0, dx, 0, 1, 0);
  cv::warpAffine(bgr, out, M, bgr.size(), cv::INTER_LINEAR, cv::BORDER_CONSTANT, cv::Scalar(114, 114, 114));
  return out;
}

}  // namespace omnidist::engine
