// Boxes, coverage masks and outlines of the rendered objects from the
// per-supersample object-id buffer.
#include <opencv2/imgproc.hpp>

#include "omnidist/data/synth.hpp"
#include "synth_internal.hpp"

namespace omnidist::data::synth_detail {

std::vector<SynthRenderedObject> extract_silhouettes(const SynthScene& s, const cv::Mat1s& ids,
                                                     int ss, bool keep_masks, int min_samples) {
  // Boxes at subsample precision; masks and outlines per pixel.
  const int n = int(s.objects.size());
  const int SW = ids.cols, SH = ids.rows, W = SW / ss, H = SH / ss;
  const double inv = 1.0 / ss;
  std::vector<SynthRenderedObject> out;
  std::vector<int> x0(n, SW), y0(n, SH), x1(n, -1), y1(n, -1), cnt(n, 0);
  for (int y = 0; y < SH; ++y) {
    const int16_t* row = ids.ptr<int16_t>(y);
    for (int x = 0; x < SW; ++x) {
      int k = row[x];
      if (k < 0) continue;
      x0[k] = std::min(x0[k], x);
      x1[k] = std::max(x1[k], x);
      y0[k] = std::min(y0[k], y);
      y1[k] = std::max(y1[k], y);
      ++cnt[k];
    }
  }
  for (int k = 0; k < n; ++k) {
    if (cnt[k] < min_samples) continue;
    SynthRenderedObject o;
    o.scene_index = k;
    o.cls = s.objects[k].cls;
    o.distance = s.objects[k].distance;
    o.visible_samples = cnt[k];
    o.box = {x0[k] * inv, y0[k] * inv, (x1[k] + 1) * inv, (y1[k] + 1) * inv};
    // Per-pixel coverage within the box.
    int px0 = x0[k] / ss, py0 = y0[k] / ss, px1 = x1[k] / ss, py1 = y1[k] / ss;
    cv::Mat1b cov(py1 - py0 + 1, px1 - px0 + 1, uint8_t(0));
    for (int y = y0[k]; y <= y1[k]; ++y) {
      const int16_t* row = ids.ptr<int16_t>(y);
      for (int x = x0[k]; x <= x1[k]; ++x)
        if (row[x] == k) ++cov(y / ss - py0, x / ss - px0);
    }
    cv::Mat1b bin = cov >= (ss * ss + 1) / 2;
    if (cv::countNonZero(bin) == 0) bin = cov > 0;
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(bin, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    std::vector<cv::Point> poly;
    if (contours.size() == 1) {
      cv::approxPolyDP(contours[0], poly, 0.5, true);
    } else {  // split by occlusion: one outline around all pieces
      std::vector<cv::Point> all;
      for (auto& c : contours) all.insert(all.end(), c.begin(), c.end());
      cv::convexHull(all, poly);
    }
    for (auto& p : poly) o.polygon.emplace_back(float(p.x + px0 + 0.5), float(p.y + py0 + 0.5));
    if (keep_masks) {
      o.coverage = cv::Mat::zeros(H, W, CV_8U);
      cov.copyTo(o.coverage(cv::Rect(px0, py0, cov.cols, cov.rows)));
    }
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace omnidist::data::synth_detail
