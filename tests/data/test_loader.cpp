#include "catch_torch.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <fstream>
#include <set>

#include "data/data_test_util.hpp"
#include "omnidist/data/dataset.hpp"
#include "omnidist/data/loader.hpp"

using namespace omnidist::data;
using omnidist::data::test::TempDir;

namespace {

// n images of 80x60 with one or two filled rectangles each; labels with distances.
std::string make_dataset(const TempDir& tmp, int n, int corrupt = -1) {
  DatasetConfig c;
  c.names = {"a", "b"};
  c.d_max = 50;
  DatasetWriter w(tmp.str(), c);
  for (int i = 0; i < n; ++i) {
    Sample s;
    s.stem = cv::format("im%03d", i);
    s.image = cv::Mat(60, 80, CV_8UC3, cv::Scalar(10 + i, 20, 30));
    for (int k = 0; k <= i % 2; ++k) {
      cv::Rect r(5 + 3 * i % 40 + 30 * k, 8 + k * 20, 12, 10);
      cv::rectangle(s.image, r, cv::Scalar(200, 100 + 50 * k, 0), cv::FILLED);
      Object o;
      o.cls = k;
      o.box = cv::Rect2f(r);
      o.distance = float(i) + 0.5f * k;
      s.objects.push_back(o);
    }
    s.camera_height = i % 3 == 0 ? -1.f : 2.f + i;
    w.add("train", s, ".png");
  }
  w.finish();
  if (corrupt >= 0) std::ofstream(tmp / cv::format("images/train/im%03d.png", corrupt)) << "junk";
  return tmp.str();
}

std::vector<Batch> epoch(Loader& l, int e) {
  std::vector<Batch> out;
  l.start_epoch(e);
  while (auto b = l.next()) out.push_back(std::move(*b));
  return out;
}

LoaderOptions opts(int workers) {
  LoaderOptions o;
  o.imgsz = 64;
  o.batch = 4;
  o.workers = workers;
  o.prefetch = 2;
  o.seed = 7;
  o.augment = TransformOptions();
  o.augment.rotate = 180;
  o.augment.flipud = 0.5f;
  o.augment.min_area_ratio = 0;
  return o;
}

bool same(const std::vector<Batch>& a, const std::vector<Batch>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!a[i].images.equal(b[i].images) || !a[i].targets.equal(b[i].targets) ||
        !a[i].heights.equal(b[i].heights))
      return false;
    for (size_t k = 0; k < a[i].info.size(); ++k)
      if (a[i].info[k].stem != b[i].info[k].stem) return false;
  }
  return true;
}

}  // namespace

TEST_CASE("loader: deterministic per (seed, epoch) whatever the workers", "[data][loader]") {
  TempDir tmp("loader");
  auto root = make_dataset(tmp, 10);
  Loader l0(Dataset::open(root, "train"), opts(0));
  Loader l1(Dataset::open(root, "train"), opts(1));
  Loader l2(Dataset::open(root, "train"), opts(2));
  CHECK(l0.batches_per_epoch() == 3);
  auto a = epoch(l0, 3), b = epoch(l1, 3), c = epoch(l2, 3);
  REQUIRE(a.size() == 3);
  CHECK(a[2].size() == 2);
  CHECK(same(a, b));
  CHECK(same(a, c));
  CHECK(same(a, epoch(l2, 3)));   // the same epoch again
  CHECK_FALSE(same(a, epoch(l2, 4)));  // another epoch: other order and augmentation
  auto o = opts(2);
  o.cache = true;
  Loader lc(Dataset::open(root, "train"), o);
  epoch(lc, 0);
  CHECK(same(a, epoch(lc, 3)));  // from the cache: identical
}

TEST_CASE("loader: collate shapes and contents", "[data][loader]") {
  TempDir tmp("loader");
  auto root = make_dataset(tmp, 6);
  auto o = opts(1);
  o.shuffle = false;
  o.augment = TransformOptions::none();
  Loader l(Dataset::open(root, "train"), o);
  auto bs = epoch(l, 0);
  REQUIRE(bs.size() == 2);
  const auto& b = bs[0];
  CHECK(b.images.sizes() == torch::IntArrayRef({4, 3, 64, 64}));
  CHECK(b.images.dtype() == torch::kFloat32);
  CHECK(b.images.min().item<float>() >= 0);
  CHECK(b.images.max().item<float>() <= 1);
  CHECK(b.heights.sizes() == torch::IntArrayRef({4}));
  CHECK(b.heights[0].item<float>() == -1);
  CHECK(b.heights[1].item<float>() == 3);
  // im000: one box, im001: two, im002: one, im003: two.
  REQUIRE(b.targets.sizes() == torch::IntArrayRef({6, 7}));
  auto t = b.targets;
  CHECK(t[0][0].item<float>() == 0);
  CHECK(t[1][0].item<float>() == 1);
  CHECK(t[2][1].item<float>() == 1);  // second object of im001 has class 1
  CHECK(t[2][6].item<float>() == Approx(1.5));
  // 80x60 → 64x48 (scale 0.8), padded 8 px top: box (5, 8, 12, 10) → centre (8.8, 18.4+... )
  const auto& info = b.info[0];
  CHECK(info.original == cv::Size(80, 60));
  CHECK(info.letterbox.scale_x == Approx(0.8));
  CHECK(info.letterbox.pad_y == 8);
  CHECK(t[0][2].item<float>() == Approx((5 + 6) * 0.8 / 64).margin(1e-5));
  CHECK(t[0][3].item<float>() == Approx(((8 + 5) * 0.8 + 8) / 64).margin(1e-5));
  CHECK(t[0][4].item<float>() == Approx(12 * 0.8 / 64).margin(1e-5));
  // RGB order: the background is BGR (10, 20, 30) → R = 30/255 at the padding-free centre row.
  CHECK(b.images[0][0][40][60].item<float>() == Approx(30 / 255.f).margin(1e-6));
  CHECK(b.images[0][2][40][60].item<float>() == Approx(10 / 255.f).margin(1e-6));
  CHECK(b.images[0][0][0][0].item<float>() == Approx(114 / 255.f).margin(1e-6));
  CHECK(info.stem == "im000");
}

TEST_CASE("loader: sharding covers the dataset once", "[data][loader]") {
  TempDir tmp("loader");
  auto root = make_dataset(tmp, 12);
  for (int n : {12, 11}) {
    std::multiset<size_t> all;
    size_t per_rank = 0;
    for (int rank = 0; rank < 3; ++rank) {
      auto o = opts(0);
      o.world_size = 3;
      o.rank = rank;
      auto ds = Dataset::open(root, "train");
      ds.truncate(size_t(n));
      Loader l(ds, o);
      auto idx = l.epoch_indices(5);
      if (rank == 0) per_rank = idx.size();
      CHECK(idx.size() == per_rank);
      all.insert(idx.begin(), idx.end());
      // Delivered batches hold exactly these samples.
      size_t k = 0;
      for (auto& b : epoch(l, 5))
        for (auto& inf : b.info) CHECK(inf.index == idx[k++]);
      CHECK(k == idx.size());
    }
    std::set<size_t> uniq(all.begin(), all.end());
    CHECK(uniq.size() == size_t(n));
    CHECK(all.size() == size_t((n + 2) / 3 * 3));  // padded by repeating the start
  }
  // The same permutation on every rank: rank r's k-th index is perm[3k + r].
  auto o = opts(0);
  Loader single(Dataset::open(root, "train"), o);
  auto perm = single.epoch_indices(5);
  o.world_size = 3;
  o.rank = 1;
  Loader r1(Dataset::open(root, "train"), o);
  auto mine = r1.epoch_indices(5);
  for (size_t k = 0; k < mine.size(); ++k) CHECK(mine[k] == perm[3 * k + 1]);
}

TEST_CASE("loader: bad samples are warned about and skipped", "[data][loader]") {
  TempDir tmp("loader");
  auto root = make_dataset(tmp, 8, 2);
  std::ofstream(tmp / "labels/train/im005.txt") << "0 0.5 0.5 0.1 0.1 -2\n";
  auto o = opts(2);
  o.shuffle = false;
  Loader l(Dataset::open(root, "train"), o);
  l.diagnostics().set_quiet(true);
  auto bs = epoch(l, 0);
  size_t n = 0;
  for (auto& b : bs) n += size_t(b.size());
  CHECK(n == 6);
  CHECK(l.diagnostics().count() == 2);
  auto issues = l.diagnostics().issues();
  CHECK(issues[0].file.find("im002.png") != std::string::npos);
  CHECK(issues[1].file.find("im005.txt") != std::string::npos);
  CHECK(issues[1].line == 1);
  epoch(l, 1);
  CHECK(l.diagnostics().count() == 2);  // warned once, not every epoch
}

TEST_CASE("loader: augmented boxes stay on their objects", "[data][loader]") {
  TempDir tmp("loader");
  auto root = make_dataset(tmp, 4);
  auto o = opts(0);
  o.augment.hsv_h = o.augment.hsv_s = o.augment.hsv_v = 0;
  Loader l(Dataset::open(root, "train"), o);
  for (int e = 0; e < 3; ++e) {
    for (size_t i = 0; i < 4; ++i) {
      auto it = l.make_item(i, e);
      REQUIRE(it);
      for (auto& ob : it->objects) {
        cv::Rect r = cv::Rect(cv::Rect2f(ob.box)) & cv::Rect(0, 0, 64, 64);
        cv::Mat roi;
        cv::extractChannel(it->image(r), roi, 0);  // blue = 200 on the rectangles
        CHECK(cv::countNonZero(roi > 150) > 0.3 * r.area());
        CHECK(ob.distance == Approx(float(i) + 0.5f * ob.cls));
      }
    }
  }
}

TEST_CASE("loader: mosaic and perspective terms stay deterministic and in the image",
          "[data][loader]") {
  TempDir tmp("loader");
  auto root = make_dataset(tmp, 8);
  auto o = opts(0);
  o.augment.mosaic = 1;
  o.augment.scale = 0.5f;
  o.augment.translate = 0.1f;
  Loader a(Dataset::open(root, "train"), o);
  o.workers = 2;
  Loader b(Dataset::open(root, "train"), o);
  auto ea = epoch(a, 2), eb = epoch(b, 2);
  CHECK(same(ea, eb));
  for (auto& batch : ea) {
    CHECK(batch.images.size(2) == 64);
    if (batch.targets.size(0) == 0) continue;
    auto t = batch.targets;
    CHECK(t.select(1, 2).min().item<float>() >= 0);
    CHECK(t.select(1, 2).max().item<float>() <= 1);
    CHECK(t.select(1, 4).min().item<float>() > 0);
    CHECK((t.select(1, 2) - t.select(1, 4) / 2).min().item<float>() >= -1e-5);
    CHECK((t.select(1, 3) + t.select(1, 5) / 2).max().item<float>() <= 1 + 1e-5);
    for (auto& inf : batch.info) CHECK(inf.augmented);
  }
}

TEST_CASE("every item carries its label file's objects in original pixels (cached or not)", "[data][loader]") {
  TempDir tmp("loader_original_objects");
  auto ds = Dataset::open(make_dataset(tmp, 6), "train");
  for (bool cache : {false, true}) {
    LoaderOptions o = opts(0);
    o.cache = cache;
    Loader l(ds, o);
    for (int e = 0; e < 2; ++e)  // the second epoch of a cached loader reads the cache
      for (const auto& b : epoch(l, e))
        for (const auto& info : b.info) {
          const auto want = ds.load(info.index)->objects;
          REQUIRE(info.original_objects.size() == want.size());
          for (size_t k = 0; k < want.size(); ++k) {
            CHECK(info.original_objects[k].cls == want[k].cls);
            CHECK(info.original_objects[k].box == want[k].box);
            CHECK(info.original_objects[k].distance == want[k].distance);
          }
        }
  }
}
