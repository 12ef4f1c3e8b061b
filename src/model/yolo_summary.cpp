// Layer table and analytic FLOP count of a Yolo.
#include <cstdio>

#include <fmt/format.h>
#include <sstream>

#include "omnidist/model/yolo.hpp"

namespace omnidist::model {
namespace nn = torch::nn;

static int64_t count(const nn::Module& m) {
  int64_t n = 0;
  for (const auto& p : m.parameters()) n += p.numel();
  return n;
}

std::string YoloImpl::summary() const {
  std::ostringstream os;
  os << fmt::format("{:>4} {:>18} {:>3} {:>10}  {:<12} {}\n", "", "from", "n", "params", "module", "arguments");
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    const auto& L = layers_[i];
    std::string from;
    const auto& raw = spec_.layers[i].from;
    if (raw.size() == 1) {
      from = std::to_string(raw[0]);
    } else {
      from = "[";
      for (std::size_t k = 0; k < raw.size(); ++k) from += (k ? ", " : "") + std::to_string(raw[k]);
      from += "]";
    }
    os << fmt::format("{:>4} {:>18} {:>3} {:>10}  {:<12} {}\n", i, from, L.number,
                      static_cast<long long>(count(*model->ptr(i))), L.module, L.args);
  }
  if (!height_head.is_empty()) {
    os << fmt::format("{:>4} {:>18} {:>3} {:>10}  {:<12} {}\n", "h", height_source_, 1,
                      static_cast<long long>(count(*height_head)), "HeightHead",
                      "[GAP, " + std::to_string(options_.height_head().hidden()) + ", 1]");
  }
  return os.str();
}

double YoloImpl::gflops(int imgsz) const {
  using HW = std::pair<int64_t, int64_t>;
  std::vector<HW> dims(layers_.size());
  const HW input{imgsz, imgsz};
  double f = 0;
  for (std::size_t i = 0; i < layers_.size(); ++i) {
    const auto& L = layers_[i];
    auto in = [&](int j) { return j < 0 ? input : dims[j]; };
    auto [h, w] = in(L.from[0]);
    auto mod = model->ptr(i);
    switch (L.kind) {
      case LayerInfo::kConv: f += mod->as<ConvImpl>()->flops(h, w); break;
      case LayerInfo::kRepConv: f += mod->as<RepConvImpl>()->flops(h, w); break;
      case LayerInfo::kSPPCSPC: f += mod->as<SPPCSPCImpl>()->flops(h, w); break;
      case LayerInfo::kSequential:
        for (auto& c : mod->children()) {
          if (auto* cv = c->as<ConvImpl>()) f += cv->flops(h, w);
          if (auto* rc = c->as<RepConvImpl>()) f += rc->flops(h, w);
        }
        break;
      case LayerInfo::kMP: {
        const auto k = mod->as<MPImpl>()->k();
        h = (h - k) / k + 1;
        w = (w - k) / k + 1;
        break;
      }
      case LayerInfo::kSP: {
        const auto* sp = mod->as<SPImpl>();
        h = (h + 2 * (sp->k() / 2) - sp->k()) / sp->s() + 1;
        w = (w + 2 * (sp->k() / 2) - sp->k()) / sp->s() + 1;
        break;
      }
      case LayerInfo::kUpsample: {
        const auto s = mod->as<UpsampleImpl>()->scale();
        h *= s;
        w *= s;
        break;
      }
      case LayerInfo::kConcat: break;
      case LayerInfo::kDetect: {
        std::vector<HW> hw;
        for (int j : L.from) hw.push_back(in(j));
        f += mod->as<DetectImpl>()->flops(hw);
        break;
      }
    }
    dims[i] = {h, w};
  }
  if (!height_head.is_empty()) {
    const double c = double(layers_[height_source_].c2), hid = options_.height_head().hidden();
    f += 2.0 * c * hid + 2.0 * hid;
  }
  return f / 1e9;
}

}  // namespace omnidist::model
