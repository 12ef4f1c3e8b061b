// Which tensors of an int8 model stay s8 between convolutions, and the
// shared scales that needs (model/int8_model.hpp int8_scale_groups,
// plan_int8_activations).
#include <algorithm>
#include <numeric>

#include "omnidist/model/int8_model.hpp"
#include "omnidist/model/modules.hpp"

namespace omnidist::model {

namespace {

struct UnionFind {
  std::vector<int> parent;
  explicit UnionFind(int n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int find(int a) { return parent[a] == a ? a : parent[a] = find(parent[a]); }
  void join(int a, int b) { parent[find(a)] = find(b); }
};

bool passes_codes(LayerInfo::Kind k) {
  return k == LayerInfo::kConcat || k == LayerInfo::kMP || k == LayerInfo::kSP || k == LayerInfo::kUpsample;
}

// The value a site reads: a layer-level convolution ("model.<i>") reads
// layer from[0]'s output (the network input: id L); a convolution inside a
// layer (SPPCSPC's cv1..cv7) reads a tensor of its own (ids past L).
int site_value(const YoloImpl& m, const Int8Site& s, int k) {
  const int L = int(m.layers().size());
  if (s.name != "model." + std::to_string(s.layer)) return L + 1 + k;
  const int j = m.layers()[s.layer].from.at(0);
  return j < 0 ? L : j;
}

}  // namespace

std::vector<int> int8_scale_groups(const YoloImpl& m, const std::vector<Int8Site>& sites) {
  const auto& layers = m.layers();
  const int L = int(layers.size());
  UnionFind uf(L + 1 + int(sites.size()));
  for (int i = 0; i < L; ++i)
    if (passes_codes(layers[i].kind))
      for (int j : layers[i].from) uf.join(i, j < 0 ? L : j);
  std::vector<int> root(sites.size()), group(sites.size());
  for (std::size_t k = 0; k < sites.size(); ++k) root[k] = uf.find(site_value(m, sites[k], int(k)));
  std::vector<int> ids;  // dense group numbers, in order of first appearance
  for (std::size_t k = 0; k < sites.size(); ++k) {
    auto it = std::find(ids.begin(), ids.end(), root[k]);
    group[k] = int(it - ids.begin());
    if (it == ids.end()) ids.push_back(root[k]);
  }
  return group;
}

namespace {

// Per layer: the scale its output would carry in s8 (the input scale every
// int8 site reading its group shares; 0 where there is none or they differ).
std::vector<float> value_scales(YoloImpl& m, const std::vector<Int8Site>& sites) {
  const auto& layers = m.layers();
  const int L = int(layers.size());
  UnionFind uf(L + 1);
  for (int i = 0; i < L; ++i)
    if (passes_codes(layers[i].kind))
      for (int j : layers[i].from) uf.join(i, j < 0 ? L : j);
  std::vector<float> group_scale(L + 1, -1.f);  // -1: no site reads the group
  for (std::size_t k = 0; k < sites.size(); ++k) {
    const int v = site_value(m, sites[k], int(k));
    if (v > L) continue;
    float& g = group_scale[uf.find(v)];
    const float s = sites[k].slot->cache.input_scale();
    g = (g < 0 || g == s) ? s : 0.f;
  }
  std::vector<float> out(L);
  for (int i = 0; i < L; ++i) out[i] = std::max(0.f, group_scale[uf.find(i)]);
  return out;
}

}  // namespace

int plan_int8_activations(YoloImpl& m) {
  const auto& layers = m.layers();
  const int L = int(layers.size());
  const auto sites = int8_sites(m, 0);
  std::vector<Int8ConvSlot*> conv_site(L, nullptr);  // layer-level int8 convolutions
  for (const auto& s : sites) {
    s.slot->cache.set_output_scale(0);
    if (s.name == "model." + std::to_string(s.layer) && s.slot->cache.active()) conv_site[s.layer] = s.slot;
  }
  if (!int8_available()) return 0;
  const auto scale = value_scales(m, sites);
  std::vector<bool> s8(L);
  for (int i = 0; i < L; ++i) s8[i] = scale[i] > 0 && (conv_site[i] || passes_codes(layers[i].kind));
  // Consumers of each layer's output; a consumer that is neither an int8
  // convolution nor an s8 pass-through (Detect, an fp32 layer, the height
  // head) keeps it fp32.
  std::vector<std::vector<int>> users(L);
  std::vector<bool> fp32_user(L, false);
  for (int c = 0; c < L; ++c)
    for (int j : layers[c].from)
      if (j >= 0) users[j].push_back(c);
  if (!m.height_head.is_empty()) fp32_user[m.spec().backbone_size - 1] = true;  // the height head reads it
  for (bool changed = true; changed;) {
    changed = false;
    for (int i = 0; i < L; ++i) {
      if (!s8[i]) continue;
      bool ok = !fp32_user[i];
      for (int c : users[i]) ok = ok && (passes_codes(layers[c].kind) ? bool(s8[c]) : conv_site[c] != nullptr);
      if (passes_codes(layers[i].kind))
        for (int j : layers[i].from) ok = ok && j >= 0 && s8[j];
      if (!ok) s8[i] = false, changed = true;
    }
  }
  int n = 0;
  for (int i = 0; i < L; ++i)
    if (s8[i] && conv_site[i]) conv_site[i]->cache.set_output_scale(scale[i]), ++n;
  return n;
}

int int8_s8_output_count(const YoloImpl& m) {
  if (!m.fused()) return 0;
  int n = 0;
  for (auto& s : int8_sites(const_cast<YoloImpl&>(m), 0))  // reads the slots only
    n += s.slot->cache.output_scale() > 0 ? 1 : 0;
  return n;
}

}  // namespace omnidist::model
