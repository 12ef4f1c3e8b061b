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

}  // namespace

YoloImpl::YoloImpl(YoloOptions o) : options_(std::move(o)) {
  OD_CHECK(options_.nc() >= 1, "YoloOptions: nc must be >= 1, got ", options_.nc());
  OD_CHECK(options_.d_max() > 0, "YoloOptions: d_max must be > 0");
  OD_CHECK(options_.dist_norm() == "linear" || options_.dist_norm() == "log",
           "YoloOptions: dist_norm must be 'linear' or 'log', got '", options_.dist_norm(), "'");
  check_geo_prior_options(options_);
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
  const double gd = spec.depth_multiple, gw = spec.width_multiple;
  const int nc = options_.nc();
  const int64_t na = int64_t(spec.anchors[0].size() / 2);
  const int64_t no = 5 + nc + num_extras();
  model = register_module("model", nn::ModuleList());
  std::vector<int64_t> ch;       // output channels per layer
  std::vector<double> strides;   // output stride per layer
  const int L = int(spec.layers.size());
  save_.assign(L, false);
  for (int i = 0; i < L; ++i) {
    const LayerSpec& row = spec.layers[i];
    ArgReader a{row, spec};
    LayerInfo info;
    info.module = row.module;
    for (int f : row.from) {
      const int j = f < 0 ? i + f : f;
      info.from.push_back(j);
      if (f != -1) save_[j] = true;
    }
    auto ch_of = [&](int j) { return j < 0 ? int64_t(3) : ch[j]; };
    auto stride_of = [&](int j) { return j < 0 ? 1.0 : strides[j]; };
    const int j0 = info.from[0];
    int n = row.number > 1 ? std::max(int(std::lround(row.number * gd)), 1) : row.number;
    info.number = n;
    std::shared_ptr<nn::Module> mod;
    int64_t c2 = ch_of(j0);
    double stride = stride_of(j0);
    auto repeat = [&](auto make) -> std::shared_ptr<nn::Module> {
      if (n == 1) return make().ptr();
      nn::Sequential seq;
      for (int r = 0; r < n; ++r) seq->push_back(make());
      info.kind = LayerInfo::kSequential;
      return seq.ptr();
    };
    if (row.module == "Conv" || row.module == "RepConv") {
      if (info.from.size() != 1) a.fail("takes one input");
      const int64_t c1 = ch_of(j0);
      c2 = a.integer(0, -1);
      if (c2 <= 0) a.fail("needs the output channels as first argument");
      if (c2 != no) c2 = make_divisible(double(c2) * gw, 8);
      const bool rep = row.module == "RepConv";
      const int64_t k = a.integer(1, rep ? 3 : 1), s = a.integer(2, 1), g = a.integer(4, 1);
      const Activation act = a.act(5);
      if (rep && a.has(3)) a.fail("explicit padding is not supported for RepConv");
      info.kind = rep ? LayerInfo::kRepConv : LayerInfo::kConv;
      if (rep) {
        mod = repeat([&] { return RepConv(RepConvOptions(c1, c2, k, s).g(g).act(act)); });
      } else {
        const int64_t p = a.has(3) ? a.integer(3, -1) : -1;
        mod = repeat([&] { return Conv(ConvOptions(c1, c2, k, s).p(p).g(g).act(act)); });
      }
      stride *= double(s);
      info.args = join({c1, c2, k, s}) + (act.kind == Activation::kSiLU ? "" : " " + act.str());
    } else if (row.module == "SPPCSPC") {
      const int64_t c1 = ch_of(j0);
      c2 = make_divisible(double(a.integer(0, -1)) * gw, 8);
      if (c2 <= 0) a.fail("needs the output channels as first argument");
      const double e = a.number(3, 0.5);
      info.kind = LayerInfo::kSPPCSPC;
      mod = SPPCSPC(SPPCSPCOptions(c1, c2).e(e)).ptr();
      info.args = join({c1, c2});
    } else if (row.module == "Concat") {
      const int64_t d = a.integer(0, 1);
      if (d != 1) a.fail("only channel concatenation (dimension 1) is supported");
      c2 = 0;
      for (int j : info.from) c2 += ch_of(j);
      for (int j : info.from)
        if (stride_of(j) != stride) a.fail("inputs have different strides");
      info.kind = LayerInfo::kConcat;
      mod = Concat(d).ptr();
      info.args = "[" + std::to_string(d) + "]";
    } else if (row.module == "MP") {
      const int64_t k = a.integer(0, 2);
      info.kind = LayerInfo::kMP;
      mod = MP(k).ptr();
      stride *= double(k);
      info.args = "[" + std::to_string(k) + "]";
    } else if (row.module == "SP") {
      const int64_t k = a.integer(0, 3), s = a.integer(1, 1);
      info.kind = LayerInfo::kSP;
      mod = SP(k, s).ptr();
      stride *= double(s);
      info.args = join({k, s});
    } else if (row.module == "nn.Upsample" || row.module == "Upsample") {
      const int64_t s = a.integer(1, 2);
      if (row.args.size() > 2 && row.args[2] != "nearest" && row.args[2] != "'nearest'")
        a.fail("only mode 'nearest' is supported, got " + row.args[2]);
      if (a.has(0)) a.fail("an explicit output size is not supported; give [None, scale, 'nearest']");
      info.kind = LayerInfo::kUpsample;
      mod = Upsample(s).ptr();
      stride /= double(s);
      info.args = "[None, " + std::to_string(s) + ", 'nearest']";
    } else if (row.module == "Detect" || row.module == "IDetect") {
      if (i != L - 1) a.fail("the detection head must be the last layer");
      if (int64_t(info.from.size()) != int64_t(spec.anchors.size()))
        a.fail("has " + std::to_string(info.from.size()) + " inputs for " + std::to_string(spec.anchors.size()) +
               " anchor levels");
      std::vector<int64_t> chs;
      std::vector<double> ss;
      for (int j : info.from) {
        chs.push_back(ch_of(j));
        ss.push_back(stride_of(j));
      }
      for (std::size_t l = 1; l < ss.size(); ++l)
        if (ss[l] <= ss[l - 1]) a.fail("inputs must be ordered by increasing stride");
      info.kind = LayerInfo::kDetect;
      mod = Detect(DetectOptions(nc, spec.anchors, chs)
                       .strides(ss)
                       .extras(num_extras())
                       .implicit(row.module == "IDetect"))
                .ptr();
      c2 = no * na;
      info.args = "[nc=" + std::to_string(nc) + ", E=" + std::to_string(num_extras()) + ", ch=" + join(chs) + "]";
      detect_index_ = i;
    } else {
      throw InputError(spec.source, row.line,
                       "unsupported module '" + row.module +
                           "' (supported: Conv, RepConv, Concat, MP, SP, SPPCSPC, nn.Upsample, Detect, IDetect)");
    }
    if (n > 1 && info.kind != LayerInfo::kSequential) a.fail("'number' > 1 is only supported for Conv and RepConv");
    info.c2 = c2;
    info.stride = stride;
    ch.push_back(c2);
    strides.push_back(stride);
    model->push_back(mod);
    layers_.push_back(std::move(info));
  }
  if (detect_index_ < 0) throw InputError(spec.source, 0, "no Detect/IDetect layer");
  if (spec.anchors.size() < 1 || na < 1) throw InputError(spec.source, 0, "no anchors");
  height_source_ = spec.backbone_size - 1;
  if (options_.camera_height()) {
    save_[height_source_] = true;
    const int64_t c = ch[height_source_], hid = options_.height_hidden();
    height_head = register_module("height_head",
                                  nn::Sequential(nn::Linear(c, hid), nn::SiLU(), nn::Linear(hid, 1)));
  }
  detect()->initialize_biases();
  build_geo_prior();
}

}  // namespace omnidist::model
