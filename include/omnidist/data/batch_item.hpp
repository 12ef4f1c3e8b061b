#pragma once
// One sample as the loader hands it to collation: the network-size image
// (BGR uint8, already letterboxed and augmented), its objects in pixels of
// that image, and what evaluation needs to map predictions back.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "omnidist/data/letterbox.hpp"
#include "omnidist/data/sample.hpp"

namespace omnidist::data {

struct ImageInfo {
  std::string path, stem;
  cv::Size original;        ///< size of the image file
  LetterboxInfo letterbox;  ///< original px → network px (valid when !augmented)
  bool augmented = false;   ///< a geometric transform or mosaic was applied
  float camera_height = -1;
  std::string condition;
  size_t index = 0;  ///< index in the dataset
  /// The label file's objects in original pixels (before resize, letterbox
  /// and augmentation): the ground truth evaluation scores against.
  std::vector<Object> original_objects;
};

struct BatchItem {
  cv::Mat image;  ///< BGR uint8, network size
  std::vector<Object> objects;
  ImageInfo info;
};

}  // namespace omnidist::data
