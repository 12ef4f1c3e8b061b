// YOLOv7's load_mosaic, cropped to the central window (its mosaic_border).
#include <opencv2/imgproc.hpp>

#include <algorithm>

#include "omnidist/core/error.hpp"
#include "omnidist/data/transforms.hpp"

namespace omnidist::data {

Sample mosaic4(const std::array<const Sample*, 4>& parts, int s, const TransformOptions& o,
               Rng& rng) {
  OD_CHECK(s > 0, "mosaic: size must be > 0");
  const int S2 = 2 * s;
  cv::Mat canvas(S2, S2, CV_8UC3, cv::Scalar::all(114));
  int xc = int(rng.uniform(0.5 * s, 1.5 * s)), yc = int(rng.uniform(0.5 * s, 1.5 * s));
  Sample out;
  out.path = parts[0]->path;
  out.stem = parts[0]->stem;
  out.camera_height = parts[0]->camera_height;
  out.condition = parts[0]->condition;
  const int crop = s / 2;  // the returned window is [crop, crop + s) on the canvas
  for (int i = 0; i < 4; ++i) {
    const Sample& p = *parts[size_t(i)];
    OD_CHECK(p.image.type() == CV_8UC3, "mosaic: images must be BGR uint8");
    const int w = p.image.cols, h = p.image.rows;
    int x1a, y1a, x2a, y2a, x1b, y1b, x2b, y2b;
    if (i == 0) {
      x1a = std::max(xc - w, 0), y1a = std::max(yc - h, 0), x2a = xc, y2a = yc;
      x1b = w - (x2a - x1a), y1b = h - (y2a - y1a), x2b = w, y2b = h;
    } else if (i == 1) {
      x1a = xc, y1a = std::max(yc - h, 0), x2a = std::min(xc + w, S2), y2a = yc;
      x1b = 0, y1b = h - (y2a - y1a), x2b = std::min(w, x2a - x1a), y2b = h;
    } else if (i == 2) {
      x1a = std::max(xc - w, 0), y1a = yc, x2a = xc, y2a = std::min(S2, yc + h);
      x1b = w - (x2a - x1a), y1b = 0, x2b = w, y2b = std::min(y2a - y1a, h);
    } else {
      x1a = xc, y1a = yc, x2a = std::min(xc + w, S2), y2a = std::min(S2, yc + h);
      x1b = 0, y1b = 0, x2b = std::min(w, x2a - x1a), y2b = std::min(y2a - y1a, h);
    }
    if (x2a > x1a && y2a > y1a)
      p.image(cv::Rect(x1b, y1b, x2b - x1b, y2b - y1b))
          .copyTo(canvas(cv::Rect(x1a, y1a, x2a - x1a, y2a - y1a)));
    // Objects: offset into the window, clipped to the pasted tile first.
    const float dx = float(x1a - x1b - crop), dy = float(y1a - y1b - crop);
    const cv::Rect2f tile(float(x1a - crop), float(y1a - crop), float(x2a - x1a),
                          float(y2a - y1a));
    for (Object ob : p.objects) {
      ob.box.x += dx, ob.box.y += dy;
      // Clip to the pasted tile, then to the window; the area test is against the whole box.
      const float full = ob.box.area();
      ob.box = ob.box & tile;
      if (ob.box.area() <= 0) continue;
      if (!clip_and_filter(ob.box, cv::Size(s, s), o)) continue;
      if (full > 0 && ob.box.area() / full < o.min_area_ratio) continue;
      for (auto& q : ob.polygon) {
        q.x = std::clamp(q.x + dx, std::max(0.f, tile.x), std::min(float(s), tile.x + tile.width));
        q.y = std::clamp(q.y + dy, std::max(0.f, tile.y), std::min(float(s), tile.y + tile.height));
      }
      out.objects.push_back(std::move(ob));
    }
  }
  out.image = canvas(cv::Rect(crop, crop, s, s)).clone();
  return out;
}

}  // namespace omnidist::data
