#include "omnidist/model/depth_anything.hpp"

#include "omnidist/core/error.hpp"
#include "omnidist/model/checkpoint.hpp"
#include "omnidist/model/weights_import.hpp"

namespace omnidist::model {

DepthAnythingOptions DepthAnythingOptions::preset(const std::string& arch, const std::string& key) {
  // The official configurations (Depth-Anything-V2 run.py model_configs and
  // dpt.py intermediate_layer_idx; DINOv2 vit_small/base/large/giant2).
  struct Row {
    const char* arch;
    int64_t dim, depth, heads, features;
    std::vector<int64_t> out_channels, taps;
    bool swiglu;
  };
  static const Row kRows[] = {
      {"vits", 384, 12, 6, 64, {48, 96, 192, 384}, {2, 5, 8, 11}, false},
      {"vitb", 768, 12, 12, 128, {96, 192, 384, 768}, {2, 5, 8, 11}, false},
      {"vitl", 1024, 24, 16, 256, {256, 512, 1024, 1024}, {4, 11, 17, 23}, false},
      {"vitg", 1536, 40, 24, 384, {1536, 1536, 1536, 1536}, {9, 19, 29, 39}, true},
  };
  for (const auto& r : kRows) {
    if (arch != r.arch) continue;
    DepthAnythingOptions o;
    o.arch(arch).taps(r.taps);
    o.encoder(DinoV2Options().embed_dim(r.dim).depth(r.depth).num_heads(r.heads).swiglu(r.swiglu));
    o.head(DptHeadOptions().in_channels(r.dim).features(r.features).out_channels(r.out_channels));
    return o;
  }
  throw ConfigError(key, "unknown Depth-Anything-V2 size '" + arch + "' (vits | vitb | vitl | vitg)");
}

void DepthAnythingImpl::reset() {
  OD_CHECK(options.taps().size() == 4, "Depth-Anything: the head reads 4 encoder blocks, got ", options.taps().size());
  OD_CHECK(options.head().in_channels() == options.encoder().embed_dim(), "Depth-Anything: head in_channels ",
           options.head().in_channels(), " != encoder embed_dim ", options.encoder().embed_dim());
  pretrained = register_module("pretrained", DinoV2(options.encoder()));
  auto head = options.head();
  head.metric(options.metric());
  depth_head = register_module("depth_head", DptHead(head));
}

torch::Tensor DepthAnythingImpl::forward(const torch::Tensor& x) {
  const int64_t p = options.encoder().patch_size();
  const int64_t rows = x.size(2) / p, cols = x.size(3) / p;
  auto d = depth_head(pretrained->intermediate_layers(x, options.taps()), rows, cols, p);
  d = options.metric() ? d * options.max_depth() : torch::relu(d);
  return d.squeeze(1);
}

int64_t DepthAnythingImpl::num_parameters() const {
  int64_t n = 0;
  for (const auto& t : parameters()) n += t.numel();
  return n;
}

double DepthAnythingImpl::gflops(int64_t h, int64_t w) const {
  // Matrix products and convolutions (2 FLOPs per multiply-add); the
  // elementwise work and the resampling are left out.
  const auto& e = options.encoder();
  const int64_t p = e.patch_size(), rows = h / p, cols = w / p, n = rows * cols + 1, d = e.embed_dim();
  const double hidden = e.swiglu() ? 2.0 * ((static_cast<int64_t>(d * e.mlp_ratio()) * 2 / 3 + 7) / 8 * 8)
                                   : d * e.mlp_ratio();
  const double per_block = 2.0 * n * (3.0 * d * d + d * d) + 2.0 * 2.0 * n * n * d +
                           2.0 * n * d * hidden * (e.swiglu() ? 1.5 : 2.0);
  const int64_t blocks = options.taps().back() + 1;
  double f = 2.0 * rows * cols * d * 3 * p * p + blocks * per_block;
  // The head: projections, resize layers, 3×3 layer_rn convs, four fusion
  // blocks (two residual units of two 3×3 convs each, and a 1×1), output convs.
  const auto& oc = options.head().out_channels();
  const int64_t fe = options.head().features();
  const double s[4] = {16.0, 4.0, 1.0, 0.25};  // area of each tap's map relative to rows·cols
  const double cells = static_cast<double>(rows * cols);
  for (int i = 0; i < 4; ++i) {
    f += 2.0 * cells * d * oc[i];  // projects
    if (i == 0) f += 2.0 * cells * 16 * oc[0] * oc[0];
    if (i == 1) f += 2.0 * cells * 4 * oc[1] * oc[1];
    if (i == 3) f += 2.0 * cells * 0.25 * oc[3] * oc[3] * 9;
    f += 2.0 * cells * s[i] * oc[i] * fe * 9;  // layerN_rn
    const double units = i == 3 ? 1 : 2;        // refinenet4 reads no skip
    f += 2.0 * cells * s[i] * fe * fe * 9 * 2 * units;
    f += 2.0 * cells * s[i] * 4 * fe * fe;  // out_conv after the ×2 resize
  }
  f += 2.0 * cells * 64 * fe * (fe / 2) * 9;                      // output_conv1 at 8× the grid
  f += 2.0 * h * w * ((fe / 2) * 32 * 9 + 32);                     // output_conv2 at full size
  return f / 1e9;
}

void load_depth_anything_weights(DepthAnythingImpl& m, const std::string& path) {
  StateDict sd = read_state_dict_file(path);
  const std::string diff = state_dict_difference(m, sd);
  if (!diff.empty())
    throw InputError(path, 0, "not a Depth-Anything-V2 " + m.options.arch() + (m.options.metric() ? " metric" : "") +
                                  " state dict: " + diff);
  load_state_dict(m, sd);
}

}  // namespace omnidist::model
