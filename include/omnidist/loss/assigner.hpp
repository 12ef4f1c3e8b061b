#pragma once
// Target assignment for the YOLOv7 loss.
//  * 3-positive rule: a target goes to every anchor whose width/height ratio
//    is within anchor_t, in its own cell and the 2 nearest neighbour cells.
//  * OTA (SimOTA): the 3-positive candidates are re-ranked per image by a
//    cost = BCE(sqrt(cls·obj), onehot) + 3·(−log IoU); each target keeps its
//    dynamic_k = max(1, int(Σ top-10 IoU)) cheapest candidates, and a candidate
//    claimed by several targets goes to the cheapest.
#include <torch/torch.h>

#include <vector>

namespace omnidist::loss {

/// Matched anchors of one level.
struct LevelAssignment {
  torch::Tensor b, a, gj, gi;  ///< long [n]: image, anchor, row, column
  torch::Tensor tbox;          ///< [n,4]: target x,y relative to (gi,gj), w,h — grid units
  torch::Tensor anchors;       ///< [n,2]: matched anchor w,h in grid units
  torch::Tensor tcls;          ///< long [n]
  torch::Tensor tdist;         ///< [n]: distance in metres, < 0 unknown
  int64_t size() const { return b.defined() ? b.size(0) : 0; }
};

struct AssignOptions {
  double anchor_t = 4.0;
  int nc = 1;
};

/// targets: [N,7] (image, class, cx, cy, w, h normalised, distance).
/// levels: raw head outputs [B, na, ny, nx, no]. anchors_grid: [nl, na, 2] in
/// grid units (anchor pixels / stride).
std::vector<LevelAssignment> assign_3_positive(const std::vector<torch::Tensor>& levels,
                                               const torch::Tensor& targets,
                                               const torch::Tensor& anchors_grid,
                                               const AssignOptions& opt);

/// OTA assignment on top of the 3-positive candidates. strides: per level.
std::vector<LevelAssignment> assign_ota(const std::vector<torch::Tensor>& levels,
                                        const torch::Tensor& targets,
                                        const torch::Tensor& anchors_grid,
                                        const std::vector<int64_t>& strides,
                                        const AssignOptions& opt);

}  // namespace omnidist::loss
