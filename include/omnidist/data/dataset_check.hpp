#pragma once
// `omnidist dataset check`: validate every split of a dataset and summarise it.
// Problems (each an Issue with file and line): missing/corrupt image, malformed
// label or polygon line, box outside the image, negative distance other than
// -1, bad meta row, label file without an image, two images with one stem,
// unreadable calibration. Counts, class and distance histograms per split.
#include <string>
#include <vector>

#include "omnidist/data/dataset_config.hpp"
#include "omnidist/data/diagnostics.hpp"

namespace omnidist::data {

struct SplitSummary {
  std::string split;
  size_t images = 0;      ///< image files found
  size_t usable = 0;      ///< images whose image and labels are fine
  size_t background = 0;  ///< usable images without objects
  size_t objects = 0;     ///< objects of usable images
  size_t unknown_distance = 0;
  size_t beyond_d_max = 0;  ///< distances > d_max (the network clips them)
  size_t with_polygons = 0;
  size_t with_meta = 0;  ///< images that have a meta row
  size_t without_label_file = 0;  ///< images with no label file (background to YOLO)
  std::vector<size_t> classes;      ///< objects per class id
  std::vector<size_t> distance_bins;  ///< 10 bins of d_max/10 over [0, d_max]
  double d_min = 0, d_max_seen = 0, d_mean = 0;
};

struct CheckReport {
  DatasetConfig config;
  std::vector<SplitSummary> splits;
  std::vector<Issue> issues;
  bool ok() const { return issues.empty(); }
};

/// Check `path` (dataset.yaml or its folder) with `threads` decoding threads.
/// A dataset.yaml that cannot be read throws (there is nothing to check).
CheckReport check_dataset(const std::string& path, int threads = 1, bool progress = false);
/// Human-readable summary, then every problem (at most `max_issues`; < 0 = all).
std::string format_check_report(const CheckReport& r, long max_issues = -1);

}  // namespace omnidist::data
