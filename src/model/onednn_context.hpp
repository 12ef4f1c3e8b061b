#pragma once
// What the fused conv + activation path (fused_conv.cpp) and the int8 path
// (int8_conv.cpp) share: their on/off switch from the environment and, with
// oneDNN's headers, the CPU engine, the stream, the activation post-op, the
// convolution's geometry and the per-module cache of primitives by input
// shape. Private to src/model.
#include <torch/torch.h>

#include <array>
#include <atomic>
#include <cstdlib>
#include <map>
#include <string>
#include <utility>

#include "omnidist/model/modules.hpp"

#ifdef OMNIDIST_HAVE_ONEDNN
#include <oneapi/dnnl/dnnl.hpp>
#endif

namespace omnidist::model::onednn {

/// Read once: on unless the environment variable `name` is "0".
inline bool switch_from_env(const char* name) {
  const char* e = std::getenv(name);
  return !(e && std::string(e) == "0");
}

/// A tensor's version counter (0 for an undefined or inference tensor, which have none).
inline int64_t version_of(const torch::Tensor& t) { return !t.defined() || t.is_inference() ? 0 : t._version(); }

/// What a cached primitive was built from: a tensor's storage and version.
/// Equal stamps: the tensor holds the same values (in-place updates bump
/// the version, a new parameter moves the storage).
struct TensorStamp {
  const void* ptr = nullptr;
  int64_t version = -1;
  static TensorStamp of(const torch::Tensor& t) { return {t.defined() ? t.data_ptr() : nullptr, version_of(t)}; }
  bool operator==(const TensorStamp& o) const { return ptr == o.ptr && version == o.version; }
  bool operator!=(const TensorStamp& o) const { return !(*this == o); }
};

/// Entries (oneDNN primitives) by a 4-D input's shape, at most kMaxEntries:
/// a full cache is emptied before the next one is made (evaluation's
/// rectangular batches vary the shape).
template <class Entry>
class ShapeCache {
 public:
  static constexpr std::size_t kMaxEntries = 16;
  using Key = std::array<int64_t, 4>;
  /// The entry for x's shape; on a miss `make()` builds it, after
  /// `on_clear()` has run where the cache was full and was emptied.
  template <class Make, class OnClear>
  const Entry& find_or_make(const torch::Tensor& x, Make&& make, OnClear&& on_clear) {
    const Key key{x.size(0), x.size(1), x.size(2), x.size(3)};
    auto it = entries_.find(key);
    if (it != entries_.end()) return it->second;
    if (entries_.size() >= kMaxEntries) {
      entries_.clear();
      on_clear();
    }
    return entries_.emplace(key, make()).first->second;
  }
  void clear() { entries_.clear(); }

 private:
  std::map<Key, Entry> entries_;
};

#ifdef OMNIDIST_HAVE_ONEDNN
dnnl::engine& cpu_engine();  ///< one per process
dnnl::stream& cpu_stream();  ///< one per thread
/// `kind` (slope for LeakyReLU) as an eltwise post-op after what `po` holds,
/// its result multiplied by `scale` (an identity activation adds nothing).
void append_activation(dnnl::post_ops& po, Activation::Kind kind, double slope, float scale = 1.f);

/// A Conv2d's geometry for oneDNN on an [n, c, h, w] input.
struct ConvGeometry {
  dnnl::memory::dims src, weights, dst;  ///< nchw, oihw, nchw (logical dims)
  dnnl::memory::dims strides, dilates, pads;  ///< oneDNN's dilation counts from 0
  std::array<int64_t, 4> out_dims{};
};
ConvGeometry conv_geometry(const torch::Tensor& x, const torch::nn::Conv2dImpl& conv);
/// An inference convolution descriptor for `g` with the given memory descs.
dnnl::convolution_forward::desc conv_desc(const ConvGeometry& g, const dnnl::memory::desc& src,
                                          const dnnl::memory::desc& weights, const dnnl::memory::desc& bias,
                                          const dnnl::memory::desc& dst);
/// False for oneDNN's reference kernels (far slower than LibTorch's): such a
/// primitive is not used.
inline bool fast_impl(const std::string& impl_info) { return impl_info.rfind("ref", 0) != 0; }
#endif

}  // namespace omnidist::model::onednn
