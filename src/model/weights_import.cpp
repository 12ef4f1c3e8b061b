#include "omnidist/model/weights_import.hpp"

#include <caffe2/serialize/inline_container.h>
#include <torch/csrc/jit/serialization/unpickler.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cstring>
#include <regex>
#include <sstream>
#include <tuple>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/pickle_file.hpp"
#include "omnidist/model/torch_compat.hpp"

namespace omnidist::model {
namespace {

std::string shape_str(const std::vector<int64_t>& s) {
  std::ostringstream os;
  os << c10::IntArrayRef(s);
  return os.str();
}

// The per-anchor row dimension of a head tensor, or -1 when `key` is not one:
// model.<D>.m.<j>.weight|bias (dim 0) and model.<D>.im.<j>.implicit (dim 1).
int head_row_dim(const std::string& key, int detect_index) {
  const std::string p = "model." + std::to_string(detect_index) + ".";
  if (key.rfind(p, 0) != 0) return -1;
  static const std::regex m_re(R"(m\.\d+\.(weight|bias))"), im_re(R"(im\.\d+\.implicit)");
  const std::string rest = key.substr(p.size());
  if (std::regex_match(rest, m_re)) return 0;
  if (std::regex_match(rest, im_re)) return 1;
  return -1;
}

// Rows per anchor of head tensor `src` shaped like `dst` but for dimension
// `d`, or -1 when the shapes cannot be head tensors of one architecture.
int64_t head_rows(const torch::Tensor& src, const torch::Tensor& dst, int d, int64_t na) {
  if (src.dim() != dst.dim() || src.size(d) % na != 0) return -1;
  for (int64_t k = 0; k < src.dim(); ++k)
    if (k != d && src.size(k) != dst.size(k)) return -1;
  return src.size(d) / na;
}

}  // namespace

std::string ImportReport::summary() const {
  std::ostringstream os;
  if (!class_count_change.empty()) os << "class count changed (" << class_count_change << "); ";
  os << "loaded " << loaded.size() << ", partially loaded " << partially_loaded.size() << ", missing "
     << missing.size() << ", unexpected " << unexpected.size() << ", mismatched " << mismatched.size();
  for (const auto& k : partially_loaded) os << "\n  partial: " << k << " (shared head rows copied, extras at init)";
  for (const auto& k : missing) os << "\n  missing: " << k;
  for (const auto& k : unexpected) os << "\n  unexpected: " << k;
  for (const auto& m : mismatched)
    os << "\n  mismatched: " << m.key << " model " << shape_str(m.ours) << " file " << shape_str(m.theirs);
  return os.str();
}

namespace {

// A dict's kHeadLayoutKey: an integer tensor [nc, extras], nc >= 0.
HeadLayout parse_head_layout(const std::string& path, const torch::Tensor& t) {
  if (t.is_floating_point() || t.is_complex() || t.numel() != 2)
    throw InputError(path, 0,
                     std::string("'") + kHeadLayoutKey + "' must be two integers [nc, extras], got a " +
                         std::string(c10::toString(t.scalar_type())) + " tensor of " + std::to_string(t.numel()) +
                         " values");
  const auto v = t.to(torch::kLong).flatten();
  HeadLayout l{v[0].item<int64_t>(), v[1].item<int64_t>()};
  if (l.nc < 0 || l.extras < 0 || l.nc > 1000000 || l.extras > 1000)
    throw InputError(path, 0,
                     std::string("'") + kHeadLayoutKey + "' = [" + std::to_string(l.nc) + ", " +
                         std::to_string(l.extras) + "] is not a head layout (nc >= 0, extras >= 0)");
  return l;
}

}  // namespace

namespace {

// torch.save(model.state_dict()): an OrderedDict root (pickle_file.hpp,
// plain_dict_root_pickle) read through the rewritten data.pkl; the tensors
// come from the archive's records as torch::pickle_load takes them.
// Undefined when the archive's root is not an OrderedDict.
c10::IValue load_ordered_dict_archive(const std::vector<char>& bytes) {
  std::istringstream in(std::string(bytes.begin(), bytes.end()));
  caffe2::serialize::PyTorchStreamReader reader(&in);
  if (!reader.hasRecord("data.pkl")) return {};
  auto [data, size] = reader.getRecord("data.pkl");
  const std::string pkl = plain_dict_root_pickle(std::string(static_cast<const char*>(data.get()), size));
  if (pkl.empty()) return {};
  size_t pos = 0;
  auto read = [&](char* buf, size_t n) {
    const size_t k = std::min(n, pkl.size() - pos);
    std::memcpy(buf, pkl.data() + pos, k);
    pos += k;
    return k;
  };
  auto record = [&](const std::string& name) { return std::get<0>(reader.getRecord("data/" + name)); };
  torch::jit::Unpickler u(read, /*type_resolver=*/nullptr, /*obj_loader=*/nullptr, record, /*device=*/c10::nullopt);
  u.set_version(reader.version());
  return u.parse_ivalue();
}

}  // namespace

StateDict read_state_dict_file(const std::string& path, HeadLayout* layout) {
  if (layout) *layout = {};
  c10::IValue v;
  try {
    const std::vector<char> bytes = read_pickle_bytes(path);
    v = load_ordered_dict_archive(bytes);
    if (v.isNone()) v = compat::pickle_load(bytes);
  } catch (const c10::Error& e) {
    throw InputError(path, 0,
                     std::string("cannot unpickle (expected a plain dict of tensors saved by torch.save; an official "
                                 "YOLOv7 .pt must first go through scripts/convert_yolov7_weights.py): ") +
                         e.what_without_backtrace());
  }
  if (is_checkpoint(v)) {
    Checkpoint c = checkpoint_from_ivalue(v, path);
    if (layout) layout->from_checkpoint = true;
    // Our checkpoints record the class count (the head's row layout).
    if (layout && !c.config_yaml.empty()) {
      try {
        YAML::Node n = YAML::Load(c.config_yaml)["model"]["nc"];
        if (n && n.as<int>() > 0) layout->nc = n.as<int>();
      } catch (const YAML::Exception&) {
      }
    }
    return c.ema.empty() ? c.model : c.ema;
  }
  if (!v.isGenericDict()) throw InputError(path, 0, "expected a dict of tensors, got " + v.tagKind());
  StateDict sd;
  for (const auto& e : v.toGenericDict()) {
    if (!e.key().isString()) throw InputError(path, 0, "dict has a non-string key");
    if (!e.value().isTensor())
      throw InputError(path, 0, "value of '" + e.key().toStringRef() + "' is not a tensor (" + e.value().tagKind() + ")");
    sd[e.key().toStringRef()] = e.value().toTensor();
  }
  if (auto it = sd.find(kHeadLayoutKey); it != sd.end()) {
    const HeadLayout l = parse_head_layout(path, it->second);
    if (layout) *layout = l;
    sd.erase(it);
  }
  return sd;
}

void save_state_dict_file(const std::string& path, const StateDict& sd, const HeadLayout& layout) {
  c10::Dict<std::string, at::Tensor> d;
  for (const auto& [k, v] : sd) d.insert(k, v.detach().to(torch::kCPU).contiguous());
  if (layout.known()) d.insert(kHeadLayoutKey, torch::tensor({layout.nc, std::max<int64_t>(layout.extras, 0)}, torch::kLong));
  const auto bytes = compat::pickle_save(d);
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

HeadLayout head_layout(const YoloImpl& model) { return {model.nc(), model.num_extras()}; }

namespace {

// Before anything is copied: a head whose rows could be copied needs the
// file's class count, because 5 + nc + E rows read the same for every split
// of nc + E (a 2-class distance head is a 3-class official head).
void refuse_unknown_head_layout(const std::map<std::string, torch::Tensor>& ours, const StateDict& sd,
                                int detect_index, int64_t na, int64_t nc) {
  for (const auto& [key, dst] : ours) {
    const int d = head_row_dim(key, detect_index);
    auto it = sd.find(key);
    if (d < 0 || it == sd.end()) continue;
    const int64_t rows = head_rows(it->second, dst, d, na);
    if (rows - AnchorLayout::kCls >= nc)
      throw Error("the detection head's layout cannot be told apart: '" + key + "' has " + std::to_string(rows) +
                  " rows per anchor, box 4 + objectness 1 + " + std::to_string(rows - AnchorLayout::kCls) +
                  " that are classes and extra outputs in any split (" + std::to_string(rows - AnchorLayout::kCls) +
                  " official classes, or " + std::to_string(rows - AnchorLayout::kCls - 1) +
                  " classes and a distance, ...), and the file does not say which; give its class count with "
                  "model.weights_nc=N (omnidist raw: --weights-nc N), or re-save it with "
                  "scripts/convert_yolov7_weights.py, which records it");
  }
}

}  // namespace

ImportReport import_state_dict(YoloImpl& model, const StateDict& sd, const HeadLayout& file) {
  ImportReport rep;
  torch::NoGradGuard ng;
  int detect_index = -1;
  for (std::size_t i = 0; i < model.layers().size(); ++i)
    if (model.layers()[i].kind == LayerInfo::kDetect) detect_index = int(i);
  const int64_t na = model.na(), nc = model.nc(), no_ours = model.no();

  std::map<std::string, torch::Tensor> ours;
  for (auto& p : model.named_parameters()) ours[p.key()] = p.value();
  for (auto& b : model.named_buffers()) ours[b.key()] = b.value();

  if (!file.known()) refuse_unknown_head_layout(ours, sd, detect_index, na, nc);

  for (auto& [key, dst] : ours) {
    auto it = sd.find(key);
    if (it == sd.end()) {
      rep.missing.push_back(key);
      continue;
    }
    const torch::Tensor& src = it->second;
    const int d = head_row_dim(key, detect_index);
    if (d < 0) {
      if (src.sizes() == dst.sizes()) {
        dst.copy_(src);
        rep.loaded.push_back(key);
      } else {
        rep.mismatched.push_back({key, dst.sizes().vec(), src.sizes().vec()});
      }
      continue;
    }
    // Head tensor: per anchor, rows box(4) obj(1) classes(nc) extras (distance,
    // ...). Rows are mapped by meaning, never by position: equal row counts
    // with another class count (nc=1 + distance vs nc=2) must not copy the
    // distance row into a class row.
    const int64_t rows = head_rows(src, dst, d, na);
    const bool ok = rows >= 0;
    // A head with fewer rows than 5 + our nc has another class count however it is read.
    const int64_t their_nc = file.known() ? file.nc : rows - AnchorLayout::kCls;
    const int64_t their_extras = rows - AnchorLayout::kCls - their_nc;
    if (!ok || their_nc < 0 || their_extras < 0 || (file.known() && file.extras >= 0 && their_extras != file.extras)) {
      rep.mismatched.push_back({key, dst.sizes().vec(), src.sizes().vec()});
      continue;
    }
    if (their_nc != nc) {
      rep.mismatched.push_back({key, dst.sizes().vec(), src.sizes().vec()});
      rep.class_count_change =
          file.known() ? "file has " + std::to_string(their_nc) + " classes, model " + std::to_string(nc) +
                             ": detection head left at init"
                       : "file's head has " + std::to_string(rows) + " rows per anchor, fewer than 5 + the model's " +
                             std::to_string(nc) + " classes: detection head left at init";
      continue;
    }
    const int64_t extras_ours = model.layout().num_extras();
    const int64_t shared = model.layout().extras_begin() + std::min(their_extras, extras_ours);
    torch::Tensor set = torch::zeros(dst.sizes(), torch::TensorOptions().dtype(torch::kBool).device(dst.device()));
    for (int64_t a = 0; a < na; ++a) {
      dst.narrow(d, a * no_ours, shared).copy_(src.narrow(d, a * rows, shared));
      set.narrow(d, a * no_ours, shared).fill_(true);
    }
    if (their_extras == extras_ours) {
      rep.loaded.push_back(key);
    } else {
      rep.partially_loaded.push_back(key);
      rep.partial_masks[key] = set;
    }
  }
  for (const auto& [key, v] : sd)
    if (!ours.count(key)) rep.unexpected.push_back(key);
  return rep;
}

ImportReport import_weights(YoloImpl& model, const std::string& path, int64_t weights_nc) {
  HeadLayout layout;
  const StateDict sd = read_state_dict_file(path, &layout);
  if (weights_nc >= 0) {
    if (layout.known() && layout.nc != weights_nc)
      throw InputError(path, 0,
                       "the file records a head of " + std::to_string(layout.nc) +
                           " classes, model.weights_nc says " + std::to_string(weights_nc));
    layout.nc = weights_nc;
  }
  try {
    ImportReport rep = import_state_dict(model, sd, layout);
    rep.from_checkpoint = layout.from_checkpoint;
    return rep;
  } catch (const InputError&) {
    throw;
  } catch (const Error& e) {
    throw InputError(path, 0, e.what());
  }
}

torch::Tensor load_tensor_file(const std::string& path) {
  c10::IValue v;
  try {
    v = compat::pickle_load(read_pickle_bytes(path));
  } catch (const c10::Error& e) {
    throw InputError(path, 0, std::string("cannot unpickle a tensor: ") + e.what_without_backtrace());
  }
  if (!v.isTensor()) throw InputError(path, 0, "expected a single tensor, got " + v.tagKind());
  return v.toTensor();
}

void save_tensor_file(const std::string& path, const torch::Tensor& t) {
  const auto bytes = compat::pickle_save(t.detach().to(torch::kCPU).contiguous());
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

}  // namespace omnidist::model
