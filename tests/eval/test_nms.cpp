// Box ops and NMS against hand-worked cases.
#include <torch/torch.h>
#undef CHECK  // glog's CHECK (pulled in by LibTorch) clashes with Catch's
#include <catch2/catch.hpp>

#include "omnidist/model/box_ops.hpp"
#include "omnidist/eval/nms.hpp"

using namespace omnidist::eval;
using namespace omnidist::model;

namespace {
// One prediction row from a corner box: cx cy w h, obj, cls..., extras...
std::vector<float> row(float x1, float y1, float x2, float y2, float obj, std::vector<float> cls,
                       std::vector<float> extras = {}) {
  std::vector<float> r{(x1 + x2) / 2, (y1 + y2) / 2, x2 - x1, y2 - y1, obj};
  r.insert(r.end(), cls.begin(), cls.end());
  r.insert(r.end(), extras.begin(), extras.end());
  return r;
}
torch::Tensor batch(const std::vector<std::vector<float>>& rows) {
  std::vector<float> flat;
  for (auto& r : rows) flat.insert(flat.end(), r.begin(), r.end());
  return torch::tensor(flat).view({1, int64_t(rows.size()), int64_t(rows[0].size())});
}
}  // namespace

TEST_CASE("box conversions and IoU", "[eval][box]") {
  auto xyxy = torch::tensor({{0.f, 0.f, 10.f, 10.f}, {1.f, 1.f, 11.f, 11.f}});
  CHECK(torch::allclose(xywh2xyxy(xyxy2xywh(xyxy)), xyxy));
  CHECK(torch::allclose(xyxy2xywh(xyxy)[0], torch::tensor({5.f, 5.f, 10.f, 10.f})));
  auto iou = box_iou(xyxy, xyxy);
  CHECK(iou[0][0].item<float>() == Approx(1.0));
  CHECK(iou[0][1].item<float>() == Approx(81.0 / 119.0));
  auto far = torch::tensor({{50.f, 50.f, 60.f, 60.f}});
  CHECK(box_iou(xyxy, far)[0][0].item<float>() == 0.0f);
}

TEST_CASE("CIoU matches a hand-worked value and has gradients", "[eval][box]") {
  // Same size, centres 1 px apart: IoU = 90/110, enclosing diagonal² = 11² + 10²,
  // centre distance² = 1, aspect term v = 0.
  auto b1 = torch::tensor({{5.f, 5.f, 10.f, 10.f}}, torch::requires_grad());
  auto b2 = torch::tensor({{6.f, 5.f, 10.f, 10.f}});
  auto c = bbox_ciou(b1, b2);
  CHECK(c.item<float>() == Approx(90.0 / 110.0 - 1.0 / 221.0).epsilon(1e-5));
  CHECK(bbox_ciou(b2, b2).item<float>() == Approx(1.0).epsilon(1e-5));
  CHECK(bbox_iou_xywh(b1, b2).item<float>() == Approx(90.0 / 110.0).epsilon(1e-5));
  (1 - c).sum().backward();
  REQUIRE(b1.grad().defined());
  CHECK(b1.grad()[0][0].item<float>() < 0);  // moving box1 right (towards box2) raises CIoU
  // Different aspect ratios: the v term is non-zero and CIoU < IoU.
  auto b3 = torch::tensor({{5.f, 5.f, 20.f, 5.f}});
  CHECK(bbox_ciou(b2, b3).item<float>() < bbox_iou_xywh(b2, b3).item<float>());
}

TEST_CASE("NMS keeps the best of overlapping same-class boxes", "[eval][nms]") {
  // A and B overlap with IoU 81/119 = 0.68 > 0.45; C is apart; D overlaps A by 1/3.
  auto pred = batch({row(0, 0, 10, 10, 0.9f, {1.0f, 0.0f}, {12.5f}),   // A, class 0, score .9
                     row(1, 1, 11, 11, 0.8f, {1.0f, 0.0f}, {13.0f}),   // B, suppressed by A
                     row(20, 20, 30, 30, 0.7f, {0.0f, 1.0f}, {40.0f}), // C, class 1
                     row(5, 0, 15, 10, 0.6f, {1.0f, 0.0f}, {7.0f}),    // D, IoU(A) = 1/3: kept
                     row(40, 40, 50, 50, 0.5f, {0.4f, 0.1f}, {1.0f})}); // score .2 < .25: dropped
  auto out = non_max_suppression(pred, 2, NmsOptions());
  REQUIRE(out.size() == 1);
  auto d = out[0];
  REQUIRE(d.sizes() == torch::IntArrayRef({3, 7}));
  CHECK(torch::allclose(d[0], torch::tensor({0.f, 0.f, 10.f, 10.f, 0.9f, 0.f, 12.5f})));
  CHECK(torch::allclose(d[1], torch::tensor({20.f, 20.f, 30.f, 30.f, 0.7f, 1.f, 40.f})));
  CHECK(torch::allclose(d[2], torch::tensor({5.f, 0.f, 15.f, 10.f, 0.6f, 0.f, 7.f})));
  // Tighter IoU threshold: D (IoU 1/3) now goes too.
  CHECK(non_max_suppression(pred, 2, NmsOptions().iou_thres(0.3))[0].size(0) == 2);
  // max_det keeps the highest scores.
  auto top = non_max_suppression(pred, 2, NmsOptions().max_det(1))[0];
  REQUIRE(top.size(0) == 1);
  CHECK(top[0][4].item<float>() == Approx(0.9f));
}

TEST_CASE("NMS is class-aware unless agnostic", "[eval][nms]") {
  auto pred = batch({row(0, 0, 10, 10, 0.9f, {1.0f, 0.0f}), row(1, 1, 11, 11, 0.8f, {0.0f, 1.0f})});
  CHECK(non_max_suppression(pred, 2)[0].size(0) == 2);
  CHECK(non_max_suppression(pred, 2, NmsOptions().agnostic(true))[0].size(0) == 1);
}

TEST_CASE("multi-label emits one detection per class above threshold", "[eval][nms]") {
  auto pred = batch({row(0, 0, 10, 10, 1.0f, {0.9f, 0.6f, 0.1f}, {3.0f})});
  auto single = non_max_suppression(pred, 3, NmsOptions())[0];
  REQUIRE(single.size(0) == 1);
  CHECK(single[0][5].item<float>() == 0.0f);
  auto multi = non_max_suppression(pred, 3, NmsOptions().multi_label(true))[0];
  REQUIRE(multi.size(0) == 2);
  CHECK(multi[0][4].item<float>() == Approx(0.9f));
  CHECK(multi[1][4].item<float>() == Approx(0.6f));
  CHECK(multi[1][5].item<float>() == 1.0f);
  CHECK(multi[1][6].item<float>() == 3.0f);  // extras follow each label
}

TEST_CASE("single-class scores are obj alone and batches and empties", "[eval][nms]") {
  // nc = 1: cls is untrained (its loss is off), the score is obj.
  auto one = batch({row(0, 0, 10, 10, 0.6f, {0.3f}, {5.0f})});
  auto d = non_max_suppression(one, 1)[0];
  REQUIRE(d.size(0) == 1);
  CHECK(d[0][4].item<float>() == Approx(0.6f));
  auto two = torch::cat({one, torch::zeros_like(one)}, 0);  // second image: nothing above threshold
  auto out = non_max_suppression(two, 1);
  REQUIRE(out.size() == 2);
  CHECK(out[1].sizes() == torch::IntArrayRef({0, 7}));
  CHECK(nms(torch::zeros({0, 4}), torch::zeros({0}), 0.5).size(0) == 0);
  // Equal boxes, equal scores: one survives.
  auto same = torch::tensor({{0.f, 0.f, 4.f, 4.f}, {0.f, 0.f, 4.f, 4.f}});
  CHECK(nms(same, torch::tensor({0.5f, 0.5f}), 0.5).size(0) == 1);
}
