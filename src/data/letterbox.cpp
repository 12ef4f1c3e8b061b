#include "omnidist/data/letterbox.hpp"

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "omnidist/core/error.hpp"

namespace omnidist::data {

cv::Rect2f LetterboxInfo::forward(const cv::Rect2f& r) const {
  return {r.x * scale_x + pad_x, r.y * scale_y + pad_y, r.width * scale_x, r.height * scale_y};
}

cv::Rect2f LetterboxInfo::backward(const cv::Rect2f& r) const {
  return {(r.x - pad_x) / scale_x, (r.y - pad_y) / scale_y, r.width / scale_x,
          r.height / scale_y};
}

LetterboxInfo letterbox_geometry(cv::Size original, const LetterboxOptions& opt) {
  OD_CHECK(original.width > 0 && original.height > 0, "letterbox: empty image");
  OD_CHECK(opt.target.width > 0 && opt.target.height > 0 && opt.stride > 0,
           "letterbox: bad target size");
  LetterboxInfo li;
  li.original = original;
  double r = std::min(double(opt.target.width) / original.width,
                      double(opt.target.height) / original.height);
  if (!opt.scaleup) r = std::min(r, 1.0);
  li.resized = cv::Size(std::max(1, int(std::lround(original.width * r))),
                        std::max(1, int(std::lround(original.height * r))));
  double dw = opt.target.width - li.resized.width, dh = opt.target.height - li.resized.height;
  if (opt.minimal) {
    dw = std::fmod(dw, double(opt.stride));
    dh = std::fmod(dh, double(opt.stride));
  }
  dw /= 2, dh /= 2;
  // YOLOv7 rounds (dw - 0.1) for the left and (dw + 0.1) for the right side.
  int left = int(std::lround(dw - 0.1)), right = int(std::lround(dw + 0.1));
  int top = int(std::lround(dh - 0.1)), bottom = int(std::lround(dh + 0.1));
  li.output = cv::Size(li.resized.width + left + right, li.resized.height + top + bottom);
  li.scale_x = float(double(li.resized.width) / original.width);
  li.scale_y = float(double(li.resized.height) / original.height);
  li.pad_x = float(left);
  li.pad_y = float(top);
  return li;
}

cv::Mat letterbox(const cv::Mat& image, const LetterboxOptions& opt, LetterboxInfo* info) {
  auto li = letterbox_geometry(image.size(), opt);
  cv::Mat resized = image;
  if (li.resized != image.size()) {
    int interp = li.resized.width < image.cols ? cv::INTER_AREA : cv::INTER_LINEAR;
    cv::resize(image, resized, li.resized, 0, 0, interp);
  }
  cv::Mat out;
  int left = int(li.pad_x), top = int(li.pad_y);
  int right = li.output.width - li.resized.width - left;
  int bottom = li.output.height - li.resized.height - top;
  if (left || top || right || bottom) {
    cv::copyMakeBorder(resized, out, top, bottom, left, right, cv::BORDER_CONSTANT,
                       cv::Scalar::all(opt.fill));
  } else {
    out = resized.data == image.data ? image.clone() : resized;
  }
  if (info) *info = li;
  return out;
}

void letterbox_objects(std::vector<Object>& objects, const LetterboxInfo& info) {
  for (auto& o : objects) {
    o.box = info.forward(o.box);
    for (auto& p : o.polygon) p = info.forward(p);
  }
}

LetterboxInfo compose(const LetterboxInfo& a, const LetterboxInfo& b) {
  LetterboxInfo c;
  c.original = a.original;
  c.output = b.output;
  c.resized = cv::Size(int(std::lround(a.resized.width * b.scale_x)),
                       int(std::lround(a.resized.height * b.scale_y)));
  c.scale_x = a.scale_x * b.scale_x;
  c.scale_y = a.scale_y * b.scale_y;
  c.pad_x = a.pad_x * b.scale_x + b.pad_x;
  c.pad_y = a.pad_y * b.scale_y + b.pad_y;
  return c;
}

}  // namespace omnidist::data
