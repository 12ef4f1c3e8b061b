#include "omnidist/model/weights_import.hpp"

#include <regex>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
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

}  // namespace

std::string ImportReport::summary() const {
  std::ostringstream os;
  os << "loaded " << loaded.size() << ", partially loaded " << partially_loaded.size() << ", missing "
     << missing.size() << ", unexpected " << unexpected.size() << ", mismatched " << mismatched.size();
  for (const auto& k : partially_loaded) os << "\n  partial: " << k << " (shared head rows copied, extras at init)";
  for (const auto& k : missing) os << "\n  missing: " << k;
  for (const auto& k : unexpected) os << "\n  unexpected: " << k;
  for (const auto& m : mismatched)
    os << "\n  mismatched: " << m.key << " model " << shape_str(m.ours) << " file " << shape_str(m.theirs);
  return os.str();
}

StateDict read_state_dict_file(const std::string& path) {
  c10::IValue v;
  try {
    v = compat::pickle_load(read_bytes(path));
  } catch (const c10::Error& e) {
    throw InputError(path, 0,
                     std::string("cannot unpickle (expected a plain dict of tensors saved by torch.save; an official "
                                 "YOLOv7 .pt must first go through scripts/convert_yolov7_weights.py): ") +
                         e.what_without_backtrace());
  }
  if (is_checkpoint(v)) {
    Checkpoint c = checkpoint_from_ivalue(v, path);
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
  return sd;
}

void save_state_dict_file(const std::string& path, const StateDict& sd) {
  c10::Dict<std::string, at::Tensor> d;
  for (const auto& [k, v] : sd) d.insert(k, v.detach().to(torch::kCPU).contiguous());
  const auto bytes = compat::pickle_save(d);
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

ImportReport import_state_dict(YoloImpl& model, const StateDict& sd) {
  ImportReport rep;
  torch::NoGradGuard ng;
  int detect_index = -1;
  for (std::size_t i = 0; i < model.layers().size(); ++i)
    if (model.layers()[i].kind == LayerInfo::kDetect) detect_index = int(i);
  const int64_t na = model.na(), no_ours = model.no(), no_official = 5 + model.nc();

  std::map<std::string, torch::Tensor> ours;
  for (auto& p : model.named_parameters()) ours[p.key()] = p.value();
  for (auto& b : model.named_buffers()) ours[b.key()] = b.value();

  for (auto& [key, dst] : ours) {
    auto it = sd.find(key);
    if (it == sd.end()) {
      rep.missing.push_back(key);
      continue;
    }
    const torch::Tensor& src = it->second;
    if (src.sizes() == dst.sizes()) {
      dst.copy_(src);
      rep.loaded.push_back(key);
      continue;
    }
    // Head tensors with our extra rows: [na·no_official] → [na·no_ours] along one dim.
    const int d = head_row_dim(key, detect_index);
    bool partial = d >= 0 && src.dim() == dst.dim() && src.size(d) == na * no_official &&
                   dst.size(d) == na * no_ours && no_official < no_ours;
    for (int64_t k = 0; partial && k < src.dim(); ++k)
      if (k != d && src.size(k) != dst.size(k)) partial = false;
    if (partial) {
      for (int64_t a = 0; a < na; ++a)
        dst.narrow(d, a * no_ours, no_official).copy_(src.narrow(d, a * no_official, no_official));
      rep.partially_loaded.push_back(key);
    } else {
      rep.mismatched.push_back({key, dst.sizes().vec(), src.sizes().vec()});
    }
  }
  for (const auto& [key, v] : sd)
    if (!ours.count(key)) rep.unexpected.push_back(key);
  return rep;
}

ImportReport import_weights(YoloImpl& model, const std::string& path) {
  return import_state_dict(model, read_state_dict_file(path));
}

torch::Tensor load_tensor_file(const std::string& path) {
  c10::IValue v;
  try {
    v = compat::pickle_load(read_bytes(path));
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
