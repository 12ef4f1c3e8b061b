#include "omnidist/data/collate.hpp"

#include <torch/torch.h>

#include <opencv2/core.hpp>

#include "omnidist/core/error.hpp"

#ifdef __linux__
#include <sys/mman.h>
#endif
#include <cstdlib>

namespace omnidist::data {
namespace {

// A fresh [B,3,H,W] float batch is tens of MB; glibc serves it with mmap, so
// filling it costs one page fault per 4 KiB (~3.5 ms per 512² image here).
// Transparent huge pages cut that to ~0.5 ms: 2 MiB-aligned memory marked
// MADV_HUGEPAGE, owned by the tensor (freed by its deleter).
at::Tensor empty_images(int64_t B, int H, int W) {
  const size_t bytes = size_t(B) * 3 * size_t(H) * size_t(W) * sizeof(float);
  if (bytes < (size_t(8) << 20)) return torch::empty({B, 3, H, W}, torch::kFloat32);
  const size_t align = size_t(2) << 20, rounded = (bytes + align - 1) / align * align;
  void* p = std::aligned_alloc(align, rounded);
  if (!p) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  madvise(p, rounded, MADV_HUGEPAGE);
#endif
  return torch::from_blob(p, {B, 3, H, W}, [](void* q) { std::free(q); }, torch::kFloat32);
}

}  // namespace

Batch collate(const std::vector<BatchItem>& items) {
  Batch b;
  const int64_t B = int64_t(items.size());
  const int H = B ? items[0].image.rows : 0, W = B ? items[0].image.cols : 0;
  b.images = empty_images(B, H, W);
  b.heights = torch::empty({B}, torch::kFloat32);
  int64_t n = 0;
  for (const auto& it : items) n += int64_t(it.objects.size());
  b.targets = torch::empty({n, 7}, torch::kFloat32);
  float* img = b.images.data_ptr<float>();
  float* tg = b.targets.data_ptr<float>();
  float* hs = b.heights.data_ptr<float>();
  const float k = 1.f / 255.f;
  const size_t plane = size_t(H) * size_t(W);
  int64_t row = 0;
  for (int64_t i = 0; i < B; ++i) {
    const auto& it = items[size_t(i)];
    OD_CHECK(it.image.type() == CV_8UC3 && it.image.rows == H && it.image.cols == W,
             "collate: image ", it.info.stem, " is ", it.image.cols, "x", it.image.rows,
             ", expected ", W, "x", H, " BGR uint8");
    // BGR uint8 HWC → RGB float CHW with OpenCV's SIMD convert + split written
    // straight into the tensor's planes (no torch ops: loader workers call this).
    float* r = img + size_t(i) * 3 * plane;
    cv::Mat planes[3] = {cv::Mat(H, W, CV_32F, r + 2 * plane), cv::Mat(H, W, CV_32F, r + plane),
                         cv::Mat(H, W, CV_32F, r)};  // B, G, R → channels 2, 1, 0
    cv::Mat u8[3];
    cv::split(it.image, u8);
    for (int c = 0; c < 3; ++c) {
      uchar* dst = planes[c].data;
      u8[c].convertTo(planes[c], CV_32F, k);
      OD_CHECK(planes[c].data == dst, "collate: convertTo reallocated");
    }
    hs[i] = it.info.camera_height;
    for (const auto& ob : it.objects) {
      float* t = tg + 7 * row++;
      t[0] = float(i);
      t[1] = float(ob.cls);
      t[2] = (ob.box.x + ob.box.width / 2) / W;
      t[3] = (ob.box.y + ob.box.height / 2) / H;
      t[4] = ob.box.width / W;
      t[5] = ob.box.height / H;
      t[6] = ob.distance;
    }
    b.info.push_back(it.info);
  }
  return b;
}

}  // namespace omnidist::data
