#pragma once
// Collation of loader items into tensors (the data layer's only torch user).
//   images  [B, 3, H, W] float32 in [0, 1], RGB
//   targets [N, 7] float32: batch_index, class, cx, cy, w, h (normalised to
//           the network image), distance (metres, -1 unknown)
//   heights [B] float32: camera height in metres, -1 unknown
#include <ATen/core/Tensor.h>

#include <vector>

#include "omnidist/data/batch_item.hpp"

namespace omnidist::data {

struct Batch {
  at::Tensor images, targets, heights;
  std::vector<ImageInfo> info;
  int64_t size() const { return int64_t(info.size()); }
};

/// All items must share one image size (the loader's letterbox ensures it).
Batch collate(const std::vector<BatchItem>& items);

}  // namespace omnidist::data
