#include "omnidist/data/loader.hpp"

#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#include <spdlog/spdlog.h>

#include <atomic>
#include <condition_variable>
#include <exception>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "omnidist/core/config.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/core/runtime.hpp"

namespace omnidist::data {

LoaderOptions LoaderOptions::from_config(const Config& cfg, bool train) {
  LoaderOptions o;
  o.imgsz = cfg.get<int>("data.imgsz");
  o.batch = train ? cfg.get<int>("train.batch") : cfg.get<int>("eval.batch");
  o.workers = cfg.get<int>("data.workers");
  o.prefetch = cfg.get<int>("data.prefetch");
  o.shuffle = train;
  o.seed = cfg.get<uint64_t>("seed");
  o.cache = cfg.get<bool>("data.cache");
  o.augment = train ? TransformOptions::from_config(cfg) : TransformOptions::none();
  o.drop_last = false;
  return o;
}

namespace {
constexpr uint64_t kShuffleStream = 0x5348554646ull;  // "SHUFF"
}

struct Loader::Impl {
  Dataset ds;
  LoaderOptions opt;
  Diagnostics diag;

  // Decoded, resized samples (cache) and samples known to be bad.
  mutable std::mutex cache_mu;
  mutable std::vector<std::shared_ptr<const Sample>> cache;
  mutable std::vector<LetterboxInfo> resize_info;
  mutable std::vector<std::vector<Object>> original_objects;  // with the cache: labels in original pixels
  mutable std::set<size_t> bad;

  // Epoch state.
  int epoch = -1;
  std::vector<size_t> order;
  size_t nbatches = 0;
  std::vector<std::thread> threads;
  std::mutex mu;
  std::condition_variable cv;
  std::map<size_t, Batch> ready;
  size_t next_task = 0, delivered = 0;
  bool stop = false;
  std::exception_ptr error;
  size_t reported_bad = 0;

  // Decode + resize to imgsz on the long side (YOLOv7 load_image). `original`
  // (when given) receives the objects in original pixels.
  std::shared_ptr<const Sample> base(size_t i, LetterboxInfo& rinfo, std::vector<Object>* original = nullptr) const {
    {
      std::lock_guard<std::mutex> lk(cache_mu);
      if (bad.count(i)) return nullptr;
      if (opt.cache && cache[i]) {
        rinfo = resize_info[i];
        if (original) *original = original_objects[i];
        return cache[i];
      }
    }
    auto s = ds.load(i, const_cast<Diagnostics*>(&diag));
    if (!s) {
      std::lock_guard<std::mutex> lk(cache_mu);
      bad.insert(i);
      return nullptr;
    }
    LetterboxOptions lo;
    lo.target = {opt.imgsz, opt.imgsz};
    rinfo = letterbox_geometry(s->image.size(), lo);
    rinfo.output = rinfo.resized;
    rinfo.pad_x = rinfo.pad_y = 0;
    std::vector<Object> orig;
    if (original || opt.cache) orig = s->objects;
    if (rinfo.resized != s->image.size()) {
      cv::Mat r;
      cv::resize(s->image, r, rinfo.resized, 0, 0,
                 rinfo.resized.width < s->image.cols ? cv::INTER_AREA : cv::INTER_LINEAR);
      s->image = r;
      letterbox_objects(s->objects, rinfo);
    }
    auto ptr = std::make_shared<const Sample>(std::move(*s));
    if (opt.cache) {
      std::lock_guard<std::mutex> lk(cache_mu);
      cache[i] = ptr;
      resize_info[i] = rinfo;
      original_objects[i] = orig;
    }
    if (original) *original = std::move(orig);
    return ptr;
  }

  std::optional<BatchItem> item(size_t i, int ep) const {
    LetterboxInfo rinfo;
    std::vector<Object> original;
    auto b = base(i, rinfo, &original);
    if (!b) return std::nullopt;
    Rng rng(mix_seed(opt.seed, uint64_t(ep), i));
    const auto& aug = opt.augment;
    BatchItem out;
    ImageInfo& info = out.info;
    info.path = b->path;
    info.stem = b->stem;
    info.original = rinfo.original;
    info.camera_height = b->camera_height;
    info.condition = b->condition;
    info.index = i;
    info.original_objects = std::move(original);
    const cv::Point2f pp0 = opt.principal_point ? *opt.principal_point
                                                : ds.principal_point(rinfo.original);
    Sample s;
    cv::Point2f pp;
    const bool do_mosaic = rng.bernoulli(aug.mosaic);
    uint64_t partners[3] = {rng.below(ds.size()), rng.below(ds.size()), rng.below(ds.size())};
    std::shared_ptr<const Sample> parts[4] = {b, nullptr, nullptr, nullptr};
    bool mosaic_ok = do_mosaic;
    for (int k = 0; k < 3 && mosaic_ok; ++k) {
      LetterboxInfo unused;
      parts[k + 1] = base(size_t(partners[k]), unused);
      mosaic_ok = parts[k + 1] != nullptr;
    }
    if (mosaic_ok) {
      s = mosaic4({parts[0].get(), parts[1].get(), parts[2].get(), parts[3].get()}, opt.imgsz,
                  aug, rng);
      pp = {opt.imgsz / 2.f, opt.imgsz / 2.f};
      info.augmented = true;
      info.letterbox = compose(rinfo, letterbox_geometry(rinfo.resized, {{opt.imgsz, opt.imgsz}}));
    } else {
      LetterboxOptions lo;
      lo.target = {opt.imgsz, opt.imgsz};
      lo.stride = opt.stride;
      LetterboxInfo pad;
      s.image = letterbox(b->image, lo, &pad);
      s.objects = b->objects;
      letterbox_objects(s.objects, pad);
      info.letterbox = compose(rinfo, pad);
      pp = info.letterbox.forward(pp0);
    }
    if (aug.any_geometric() || aug.hsv_h || aug.hsv_s || aug.hsv_v) {
      if (s.image.data == b->image.data) s.image = s.image.clone();  // never touch the cache
      augment(s, pp, ds.config().equirect(), aug, rng);
      info.augmented = info.augmented || aug.any_geometric();
    }
    out.image = std::move(s.image);
    out.objects = std::move(s.objects);
    return out;
  }

  Batch make_batch(size_t b, int ep) const {
    const size_t B = size_t(opt.batch);
    std::vector<BatchItem> items;
    for (size_t k = b * B; k < std::min(order.size(), (b + 1) * B); ++k)
      if (auto it = item(order[k], ep)) items.push_back(std::move(*it));
    return collate(items);
  }

  void worker() {
    cv::setNumThreads(0);  // OpenCV's own pool would oversubscribe the cores
    while (true) {
      size_t b;
      {
        std::unique_lock<std::mutex> lk(mu);
        cv.wait(lk, [&] {
          return stop || next_task >= nbatches ||
                 next_task < delivered + size_t(std::max(1, opt.prefetch));
        });
        if (stop || next_task >= nbatches) return;
        b = next_task++;
      }
      try {
        Batch batch = make_batch(b, epoch);
        std::lock_guard<std::mutex> lk(mu);
        ready.emplace(b, std::move(batch));
      } catch (...) {
        std::lock_guard<std::mutex> lk(mu);
        if (!error) error = std::current_exception();
        stop = true;
      }
      cv.notify_all();
    }
  }

  void join() {
    {
      std::lock_guard<std::mutex> lk(mu);
      stop = true;
    }
    cv.notify_all();
    for (auto& t : threads) t.join();
    threads.clear();
  }
};

Loader::Loader(Dataset dataset, LoaderOptions opt) : impl_(new Impl) {
  OD_CHECK(opt.imgsz > 0 && opt.stride > 0 && opt.imgsz % opt.stride == 0,
           "loader: imgsz ", opt.imgsz, " must be a positive multiple of the stride ", opt.stride);
  OD_CHECK(opt.batch > 0, "loader: batch must be > 0");
  OD_CHECK(opt.world_size >= 1 && opt.rank >= 0 && opt.rank < opt.world_size,
           "loader: rank ", opt.rank, " outside world_size ", opt.world_size);
  OD_CHECK(opt.workers >= 0, "loader: workers must be >= 0");
  impl_->ds = std::move(dataset);
  impl_->opt = std::move(opt);
  impl_->cache.resize(impl_->ds.size());
  impl_->resize_info.resize(impl_->ds.size());
  impl_->original_objects.resize(impl_->ds.size());
}

Loader::~Loader() { impl_->join(); }

std::vector<size_t> Loader::epoch_indices(int epoch) const {
  const size_t n = impl_->ds.size();
  const auto& o = impl_->opt;
  std::vector<size_t> perm(n);
  for (size_t i = 0; i < n; ++i) perm[i] = i;
  if (o.shuffle) {
    Rng rng(mix_seed(o.seed, uint64_t(epoch), kShuffleStream));
    for (size_t i = n; i > 1; --i) std::swap(perm[i - 1], perm[rng.below(i)]);
  }
  const size_t W = size_t(o.world_size);
  if (W == 1 || n == 0) return perm;
  const size_t total = (n + W - 1) / W * W;
  for (size_t k = n; k < total; ++k) perm.push_back(perm[k - n]);
  std::vector<size_t> mine;
  for (size_t k = size_t(o.rank); k < total; k += W) mine.push_back(perm[k]);
  return mine;
}

size_t Loader::samples_per_epoch() const {
  const size_t n = impl_->ds.size(), W = size_t(impl_->opt.world_size);
  return (n + W - 1) / W;
}

size_t Loader::batches_per_epoch() const {
  const size_t n = samples_per_epoch(), B = size_t(impl_->opt.batch);
  return impl_->opt.drop_last ? n / B : (n + B - 1) / B;
}

void Loader::start_epoch(int epoch) {
  auto& m = *impl_;
  m.join();
  m.epoch = epoch;
  m.order = epoch_indices(epoch);
  m.nbatches = batches_per_epoch();
  m.order.resize(std::min(m.order.size(), m.nbatches * size_t(m.opt.batch)));
  m.ready.clear();
  m.next_task = m.delivered = 0;
  m.stop = false;
  m.error = nullptr;
  for (int t = 0; t < m.opt.workers; ++t) m.threads.emplace_back([&m] { m.worker(); });
}

std::optional<Batch> Loader::next() {
  auto& m = *impl_;
  OD_CHECK(m.epoch >= 0, "loader: call start_epoch() before next()");
  while (true) {
    if (m.delivered >= m.nbatches) {
      size_t nbad;
      {
        std::lock_guard<std::mutex> lk(m.cache_mu);
        nbad = m.bad.size();
      }
      if (nbad != m.reported_bad) {
        spdlog::warn("{} sample(s) of split '{}' skipped as bad input ({} problem(s) recorded)",
                     nbad, m.ds.split(), m.diag.count());
        m.reported_bad = nbad;
      }
      return std::nullopt;
    }
    Batch b;
    if (m.opt.workers == 0) {
      b = m.make_batch(m.delivered, m.epoch);
    } else {
      std::unique_lock<std::mutex> lk(m.mu);
      m.cv.wait(lk, [&] { return m.error || m.ready.count(m.delivered); });
      if (m.error) std::rethrow_exception(m.error);
      auto it = m.ready.find(m.delivered);
      b = std::move(it->second);
      m.ready.erase(it);
    }
    ++m.delivered;
    m.cv.notify_all();
    if (b.size() > 0) return b;
  }
}

std::optional<BatchItem> Loader::make_item(size_t index, int epoch) const {
  return impl_->item(index, epoch);
}

const Dataset& Loader::dataset() const { return impl_->ds; }
const LoaderOptions& Loader::options() const { return impl_->opt; }
Diagnostics& Loader::diagnostics() { return impl_->diag; }

}  // namespace omnidist::data
