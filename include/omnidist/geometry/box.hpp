#pragma once
// Axis-aligned pixel box shared by the geometry helpers.
//
// Pixel convention (docs/geometry.md): continuous coordinates in which the
// image spans [0, W] x [0, H]; pixel (i, j) covers [i, i+1) x [j, j+1) and its
// centre is (i + 0.5, j + 0.5). YOLO boxes are in this convention once
// multiplied by the image size; cv::remap maps use centre coordinates, so the
// map builders subtract 0.5.
namespace omnidist::geometry {

struct PixelBox {
  double x1 = 0, y1 = 0, x2 = 0, y2 = 0;
  double width() const { return x2 - x1; }
  double height() const { return y2 - y1; }
  double cx() const { return 0.5 * (x1 + x2); }
  double cy() const { return 0.5 * (y1 + y2); }
  bool contains(double x, double y) const { return x >= x1 && x <= x2 && y >= y1 && y <= y2; }
};

}  // namespace omnidist::geometry
