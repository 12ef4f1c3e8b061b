#include "omnidist/model/int8_model.hpp"

#include <algorithm>
#include <cmath>
#include <set>

#include "omnidist/core/error.hpp"
#include "omnidist/model/device_precision.hpp"
#include "omnidist/model/modules.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::model {

std::vector<Int8Site> int8_sites(YoloImpl& m, int fp32_stem) {
  OD_CHECK(m.fused(), "int8: the model must be fused first (Conv+BN folded, RepConv reparameterised)");
  std::vector<Int8Site> sites;
  const auto& layers = m.layers();
  for (int i = std::max(0, fp32_stem); i < int(layers.size()); ++i) {
    if (layers[i].kind == LayerInfo::kDetect) continue;
    const std::string base = "model." + std::to_string(i);
    for (const auto& item : m.model->ptr(i)->named_modules("", /*include_self=*/true)) {
      const std::string name = item.key().empty() ? base : base + "." + item.key();
      if (auto* c = item.value()->as<ConvImpl>(); c && c->fused())
        sites.push_back({name, i, &c->int8(), &c->fused_conv()});
      else if (auto* r = item.value()->as<RepConvImpl>(); r && r->fused())
        sites.push_back({name, i, &r->int8(), &r->fused_conv()});
    }
  }
  return sites;
}

namespace {

// Runs `images` through `m` in fp32 with `observe(site index, input)` set on
// every site, then takes the observers off again.
void observe_all(YoloImpl& m, std::vector<Int8Site>& sites, const std::vector<torch::Tensor>& images,
                 const std::function<void(std::size_t, const torch::Tensor&)>& observe) {
  struct Reset {
    std::vector<Int8Site>& s;
    ~Reset() {
      for (auto& x : s) x.slot->observe = nullptr;
    }
  } reset{sites};
  for (std::size_t k = 0; k < sites.size(); ++k)
    sites[k].slot->observe = [&observe, k](const torch::Tensor& x) { observe(k, x); };
  torch::NoGradGuard ng;
  for (const auto& x : images) m.forward(compat::to_channels_last(x));
}

}  // namespace

Int8Calibration calibrate_int8(YoloImpl& m, const std::vector<torch::Tensor>& images,
                               const Int8CalibrationOptions& o) {
  OD_CHECK(!images.empty(), "int8 calibration: no images");
  OD_CHECK(compute_dtype(m) == torch::kFloat, "int8 calibration: the model must be in fp32");
  auto sites = int8_sites(m, o.fp32_stem);
  // Calibrate what fp32 computes: no site may already run int8.
  std::vector<std::pair<float, float>> was(sites.size());
  for (std::size_t k = 0; k < sites.size(); ++k) {
    auto& c = sites[k].slot->cache;
    was[k] = {c.input_scale(), c.output_scale()};
    c.set_input_scale(0);
    c.set_output_scale(0);
  }
  // One clip per group of tensors that share a scale (int8_scale_groups),
  // from the inputs of every site in the group.
  const auto group = int8_scale_groups(m, sites);
  const int groups = sites.empty() ? 0 : *std::max_element(group.begin(), group.end()) + 1;
  std::vector<float> max_abs(groups, 0.f);
  observe_all(m, sites, images, [&](std::size_t k, const torch::Tensor& x) {
    max_abs[group[k]] = std::max(max_abs[group[k]], x.detach().abs().max().item<float>());
  });
  std::vector<AbsHistogram> hist;
  for (float mx : max_abs) hist.emplace_back(mx, o.bins);
  observe_all(m, sites, images, [&](std::size_t k, const torch::Tensor& x) {
    auto& h = hist[group[k]];
    if (!(h.max_abs > 0)) return;
    auto c = torch::histc(x.detach().abs().to(torch::kFloat), o.bins, 0, h.max_abs).to(torch::kDouble).contiguous();
    h.add_counts(std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel()));
  });
  Int8Calibration cal;
  cal.method = clip_method_name(o.method);
  cal.percentile = o.percentile;
  cal.fp32_stem = o.fp32_stem;
  for (const auto& x : images) cal.images += int(x.size(0));
  std::vector<float> scale(groups);
  for (int g = 0; g < groups; ++g) scale[g] = symmetric_scale(choose_clip(hist[g], o.method, o.percentile));
  for (std::size_t k = 0; k < sites.size(); ++k) {
    cal.input_scales[sites[k].name] = scale[group[k]];
    sites[k].slot->cache.set_input_scale(was[k].first);
    sites[k].slot->cache.set_output_scale(was[k].second);
  }
  return cal;
}

void apply_int8(YoloImpl& m, const Int8Calibration& c, const std::string& source) {
  auto sites = int8_sites(m, c.fp32_stem);
  std::set<std::string> used;
  for (auto& s : sites) {
    auto it = c.input_scales.find(s.name);
    if (it == c.input_scales.end())
      throw InputError(source, 0, "int8 calibration has no scale for " + s.name +
                                      " (calibrated for another model; run omnidist quantize again)");
    used.insert(s.name);
  }
  for (const auto& [name, scale] : c.input_scales)
    if (!used.count(name))
      throw InputError(source, 0, "int8 calibration names " + name + ", which this model has no int8 convolution for");
  clear_int8(m);
  for (auto& s : sites) s.slot->cache.set_input_scale(c.input_scales.at(s.name));
  plan_int8_activations(m);
}

void clear_int8(YoloImpl& m) {
  if (!m.fused()) return;
  for (auto& s : int8_sites(m, 0)) {
    s.slot->cache.set_input_scale(0);
    s.slot->cache.set_output_scale(0);
  }
}

int int8_site_count(const YoloImpl& m) {
  if (!m.fused()) return 0;
  int n = 0;
  for (auto& s : int8_sites(const_cast<YoloImpl&>(m), 0))  // reads the slots only
    n += s.slot->cache.active() ? 1 : 0;
  return n;
}

std::string inference_precision_name(const YoloImpl& m) {
  return int8_site_count(m) > 0 ? "int8" : dtype_precision_name(compute_dtype(m));
}

}  // namespace omnidist::model
