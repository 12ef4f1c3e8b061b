#pragma once
// Pictures of what the model sees, as YOLO users know them from the run
// folder: train_batchN.jpg (a training batch after augmentation: checks the
// fisheye rotation/flip/mosaic), val_batchN_labels.jpg / val_batchN_pred.jpg
// (ground truth vs predictions with distances in metres) and labels.jpg
// (class counts, box sizes, distance histogram of the training labels).
#include <ATen/core/Tensor.h>

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "omnidist/data/collate.hpp"

namespace omnidist::data {
class Dataset;
}

namespace omnidist::engine {

/// Up to `max_images` images of the batch in a grid (at most `max_side` px a
/// side), boxes and "class d m" labels from the batch targets, or — when
/// `preds` is given — from those detections ([n, 6 + E] network pixels: x1 y1
/// x2 y2 score class [distance]) with score > `conf`.
cv::Mat batch_mosaic(const data::Batch& b, const std::vector<std::string>& names,
                     const std::vector<at::Tensor>* preds = nullptr, double conf = 0.25, int max_images = 16,
                     int max_side = 1920);
/// labels.jpg: class counts, box width/height histograms (fraction of the
/// image) and the distance histogram of every label of `ds`.
cv::Mat label_statistics(const data::Dataset& ds, double d_max);
/// JPEG bytes (quality 90) / written atomically.
std::string encode_jpg(const cv::Mat& bgr);
void save_jpg(const std::string& path, const cv::Mat& bgr);

}  // namespace omnidist::engine
