// Builds the layer list of a Yolo from its ModelSpec, following the official
// parse_model rules (width/depth multiples, make_divisible by 8, channel
// bookkeeping) so that parameter counts and state_dict names match.
#include <cmath>
#include <filesystem>
#include <sstream>

#include "omnidist/core/error.hpp"
#include "omnidist/model/yolo.hpp"

namespace omnidist::model {
namespace nn = torch::nn;
namespace {

int64_t make_divisible(double x, int64_t divisor) {
  return static_cast<int64_t>(std::ceil(x / double(divisor)) * double(divisor));
}

struct ArgReader {
  const LayerSpec& row;
  const ModelSpec& spec;
  bool has(std::size_t i) const { return i < row.args.size() && row.args[i] != "None"; }
  [[noreturn]] void fail(const std::string& msg) const {
    throw InputError(spec.source, row.line, row.module + ": " + msg);
  }
  int64_t integer(std::size_t i, int64_t fallback) const {
    if (!has(i)) return fallback;
    try {
      std::size_t pos = 0;
      const double v = std::stod(row.args[i], &pos);
      if (pos != row.args[i].size() || v != std::floor(v)) throw std::invalid_argument("");
      return static_cast<int64_t>(v);
    } catch (const std::exception&) {
      fail("argument " + std::to_string(i) + " ('" + row.args[i] + "') must be an integer");
    }
  }
  double number(std::size_t i, double fallback) const {
    if (!has(i)) return fallback;
    try {
      return std::stod(row.args[i]);
    } catch (const std::exception&) {
      fail("argument " + std::to_string(i) + " ('" + row.args[i] + "') must be a number");
    }
  }
  Activation act(std::size_t i) const {
    if (i >= row.args.size()) return Activation::silu();
    try {
      return Activation::parse(row.args[i]);
    } catch (const Error& e) {
      fail(e.what());
    }
  }
};

std::string join(const std::vector<int64_t>& v) {
  std::ostringstream os;
  os << "[";
  for (std::size_t i = 0; i < v.size(); ++i) os << (i ? ", " : "") << v[i];
  os << "]";
  return os.str();
}

// What every row is built with: the model-wide sizes.
struct ModelShape {
  const ModelSpec& spec;
  double gw;      ///< width multiple
  int nc;         ///< classes
  int extras;     ///< extra outputs per anchor
  int64_t na;     ///< anchors per level
  int64_t no;     ///< outputs per anchor
  std::vector<int64_t> detached_rows;  ///< rows whose gradient stops at the head (DetectOptions)
};

// One YAML row being built: its arguments, what the rows before it produced,
// and the results (the module, its output channels and stride, which start
// as the first input's).
struct RowBuild {
  RowBuild(ArgReader args, LayerInfo& layer, const std::vector<int64_t>& channels,
           const std::vector<double>& layer_strides, int repeats)
      : a(args), info(layer), ch(channels), strides(layer_strides), n(repeats), c2(ch_of(layer.from[0])),
        stride(stride_of(layer.from[0])) {}
  ArgReader a;
  LayerInfo& info;
  const std::vector<int64_t>& ch;      ///< output channels per earlier layer
  const std::vector<double>& strides;  ///< output stride per earlier layer
  int n;                               ///< repeats, after the depth multiple
  std::shared_ptr<nn::Module> mod;
  int64_t c2;
  double stride;
  int64_t ch_of(int j) const { return j < 0 ? int64_t(3) : ch[j]; }
  double stride_of(int j) const { return j < 0 ? 1.0 : strides[j]; }
};

// `n` copies of make() in a Sequential (the layer becomes kSequential), or
// the one module for n = 1.
template <class Make>
std::shared_ptr<nn::Module> repeat(int n, LayerInfo& info, Make make) {
  if (n == 1) return make().ptr();
  nn::Sequential seq;
  for (int r = 0; r < n; ++r) seq->push_back(make());
  info.kind = LayerInfo::kSequential;
  return seq.ptr();
}

void build_conv(RowBuild& r, const ModelShape& m) {
  const ArgReader& a = r.a;
  LayerInfo& info = r.info;
  if (info.from.size() != 1) a.fail("takes one input");
  const int64_t c1 = r.ch_of(info.from[0]);
  int64_t c2 = a.integer(0, -1);
  if (c2 <= 0) a.fail("needs the output channels as first argument");
  if (c2 != m.no) c2 = make_divisible(double(c2) * m.gw, 8);
  const bool rep = a.row.module == "RepConv";
  const int64_t k = a.integer(1, rep ? 3 : 1), s = a.integer(2, 1), g = a.integer(4, 1);
  const Activation act = a.act(5);
  if (rep && a.has(3)) a.fail("explicit padding is not supported for RepConv");
  info.kind = rep ? LayerInfo::kRepConv : LayerInfo::kConv;
  if (rep) {
    r.mod = repeat(r.n, info, [&] { return RepConv(RepConvOptions(c1, c2, k, s).g(g).act(act)); });
  } else {
    const int64_t p = a.has(3) ? a.integer(3, -1) : -1;
    r.mod = repeat(r.n, info, [&] { return Conv(ConvOptions(c1, c2, k, s).p(p).g(g).act(act)); });
  }
  r.c2 = c2;
  r.stride *= double(s);
  info.args = join({c1, c2, k, s}) + (act.kind == Activation::kSiLU ? "" : " " + act.str());
}

void build_sppcspc(RowBuild& r, const ModelShape& m) {
  const ArgReader& a = r.a;
  const int64_t c1 = r.ch_of(r.info.from[0]);
  r.c2 = make_divisible(double(a.integer(0, -1)) * m.gw, 8);
  if (r.c2 <= 0) a.fail("needs the output channels as first argument");
  const double e = a.number(3, 0.5);
  r.info.kind = LayerInfo::kSPPCSPC;
  r.mod = SPPCSPC(SPPCSPCOptions(c1, r.c2).e(e)).ptr();
  r.info.args = join({c1, r.c2});
}

void build_concat(RowBuild& r) {
  const ArgReader& a = r.a;
  const int64_t d = a.integer(0, 1);
  if (d != 1) a.fail("only channel concatenation (dimension 1) is supported");
  r.c2 = 0;
  for (int j : r.info.from) r.c2 += r.ch_of(j);
  for (int j : r.info.from)
    if (r.stride_of(j) != r.stride) a.fail("inputs have different strides");
  r.info.kind = LayerInfo::kConcat;
  r.mod = Concat(d).ptr();
  r.info.args = "[" + std::to_string(d) + "]";
}

void build_mp(RowBuild& r) {
  const int64_t k = r.a.integer(0, 2);
  r.info.kind = LayerInfo::kMP;
  r.mod = MP(k).ptr();
  r.stride *= double(k);
  r.info.args = "[" + std::to_string(k) + "]";
}

void build_sp(RowBuild& r) {
  const int64_t k = r.a.integer(0, 3), s = r.a.integer(1, 1);
  r.info.kind = LayerInfo::kSP;
  r.mod = SP(k, s).ptr();
  r.stride *= double(s);
  r.info.args = join({k, s});
}

void build_upsample(RowBuild& r) {
  const ArgReader& a = r.a;
  const auto& args = a.row.args;
  const int64_t s = a.integer(1, 2);
  if (args.size() > 2 && args[2] != "nearest" && args[2] != "'nearest'")
    a.fail("only mode 'nearest' is supported, got " + args[2]);
  if (a.has(0)) a.fail("an explicit output size is not supported; give [None, scale, 'nearest']");
  r.info.kind = LayerInfo::kUpsample;
  r.mod = Upsample(s).ptr();
  r.stride /= double(s);
  r.info.args = "[None, " + std::to_string(s) + ", 'nearest']";
}

void build_detect(RowBuild& r, const ModelShape& m, bool last) {
  const ArgReader& a = r.a;
  const LayerInfo& info = r.info;
  if (!last) a.fail("the detection head must be the last layer");
  if (int64_t(info.from.size()) != int64_t(m.spec.anchors.size()))
    a.fail("has " + std::to_string(info.from.size()) + " inputs for " + std::to_string(m.spec.anchors.size()) +
           " anchor levels");
  std::vector<int64_t> chs;
  std::vector<double> ss;
  for (int j : info.from) {
    chs.push_back(r.ch_of(j));
    ss.push_back(r.stride_of(j));
  }
  for (std::size_t l = 1; l < ss.size(); ++l)
    if (ss[l] <= ss[l - 1]) a.fail("inputs must be ordered by increasing stride");
  r.info.kind = LayerInfo::kDetect;
  r.mod = Detect(DetectOptions(m.nc, m.spec.anchors, chs)
                     .strides(ss)
                     .extras(m.extras)
                     .implicit(a.row.module == "IDetect")
                     .detached_rows(m.detached_rows))
              .ptr();
  r.c2 = m.no * m.na;
  r.info.args = "[nc=" + std::to_string(m.nc) + ", E=" + std::to_string(m.extras) + ", ch=" + join(chs) + "]";
}

// The module of one row, by its YAML module name.
void build_row(RowBuild& r, const ModelShape& m, bool last) {
  const std::string& module = r.a.row.module;
  if (module == "Conv" || module == "RepConv") {
    build_conv(r, m);
  } else if (module == "SPPCSPC") {
    build_sppcspc(r, m);
  } else if (module == "Concat") {
    build_concat(r);
  } else if (module == "MP") {
    build_mp(r);
  } else if (module == "SP") {
    build_sp(r);
  } else if (module == "nn.Upsample" || module == "Upsample") {
    build_upsample(r);
  } else if (module == "Detect" || module == "IDetect") {
    build_detect(r, m, last);
  } else {
    throw InputError(m.spec.source, r.a.row.line,
                     "unsupported module '" + module +
                         "' (supported: Conv, RepConv, Concat, MP, SP, SPPCSPC, nn.Upsample, Detect, IDetect)");
  }
}

}  // namespace

YoloImpl::YoloImpl(YoloOptions o) : options_(std::move(o)) {
  OD_CHECK(options_.nc() >= 1, "YoloOptions: nc must be >= 1, got ", options_.nc());
  const auto& dh = options_.distance_head();
  OD_CHECK(dh.d_max() > 0, "YoloOptions: d_max must be > 0");
  check_geo_prior_options(options_);
  layout_ = anchor_layout(options_);
  OD_CHECK(options_.distance() || dh.uncertainty() == DistanceUncertainty::kNone, "YoloOptions: distance_uncertainty '",
           to_string(dh.uncertainty()), "' needs the distance output");
  spec_ = load_model_spec(resolve_model_cfg(options_.cfg()));
  reset();
}

void YoloImpl::reset() {
  layers_.clear();
  save_.clear();
  build();
}

void YoloImpl::build() {
  const auto& spec = spec_;
  const double gd = spec.depth_multiple;
  const int nc = options_.nc();
  const int64_t na = int64_t(spec.anchors[0].size() / 2);
  // The scale head learns from the NLL on the detector's features, not into them
  // (docs/model.md "Distance uncertainty").
  std::vector<int64_t> detached;
  if (layout_.has(Extra::kDistanceScale)) detached.push_back(layout_.channel(Extra::kDistanceScale));
  const ModelShape shape{spec, spec.width_multiple, nc, num_extras(), na, layout_.no(), detached};
  model = register_module("model", nn::ModuleList());
  std::vector<int64_t> ch;       // output channels per layer
  std::vector<double> strides;   // output stride per layer
  const int L = int(spec.layers.size());
  save_.assign(L, false);
  for (int i = 0; i < L; ++i) {
    const LayerSpec& row = spec.layers[i];
    LayerInfo info;
    info.module = row.module;
    for (int f : row.from) {
      const int j = f < 0 ? i + f : f;
      info.from.push_back(j);
      if (f != -1) save_[j] = true;
    }
    int n = row.number > 1 ? std::max(int(std::lround(row.number * gd)), 1) : row.number;
    info.number = n;
    RowBuild r(ArgReader{row, spec}, info, ch, strides, n);
    build_row(r, shape, i == L - 1);
    if (info.kind == LayerInfo::kDetect) detect_index_ = i;
    if (n > 1 && info.kind != LayerInfo::kSequential) r.a.fail("'number' > 1 is only supported for Conv and RepConv");
    info.c2 = r.c2;
    info.stride = r.stride;
    ch.push_back(r.c2);
    strides.push_back(r.stride);
    model->push_back(r.mod);
    layers_.push_back(std::move(info));
  }
  if (detect_index_ < 0) throw InputError(spec.source, 0, "no Detect/IDetect layer");
  if (spec.anchors.size() < 1 || na < 1) throw InputError(spec.source, 0, "no anchors");
  height_source_ = spec.backbone_size - 1;
  if (options_.camera_height()) {
    save_[height_source_] = true;
    const int64_t c = ch[height_source_], hid = options_.height_head().hidden();
    height_head = register_module("height_head",
                                  nn::Sequential(nn::Linear(c, hid), nn::SiLU(), nn::Linear(hid, 1)));
  }
  detect()->initialize_biases();
  init_distance_scale_rows();
  build_geo_prior();
}

// The scale rows start with zero weights and the bias of b = kDistanceScaleInit:
// every anchor starts at one moderate width, so the first NLL steps neither
// explode (|y − μ|/b large for a small b) nor send gradient into the shared
// features through random weights; the rows' weights grow from there.
void YoloImpl::init_distance_scale_rows() {
  if (!layout_.has(Extra::kDistanceScale)) return;
  torch::NoGradGuard ng;
  const double p = (std::log(kDistanceScaleInit) - kLogScaleMin) / (kLogScaleMax - kLogScaleMin);
  auto d = detect();
  const int64_t c = layout_.channel(Extra::kDistanceScale);
  for (int64_t i = 0; i < d->nl(); ++i) {
    auto* conv = d->m[i]->as<torch::nn::Conv2dImpl>();
    for (int64_t a = 0; a < d->na(); ++a) {
      conv->weight[a * d->no() + c].zero_();
      conv->bias[a * d->no() + c].fill_(std::log(p / (1 - p)));
    }
  }
}

}  // namespace omnidist::model
