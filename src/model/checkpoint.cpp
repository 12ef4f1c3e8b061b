#include "omnidist/model/checkpoint.hpp"

#include <fmt/format.h>

#include <spdlog/spdlog.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"
#include "omnidist/model/pickle_file.hpp"
#include "omnidist/model/torch_compat.hpp"
#include "omnidist/model/view_extent.hpp"

namespace omnidist::model {
namespace {

std::string shape_str(c10::IntArrayRef s) {
  std::ostringstream os;
  os << s;
  return os.str();
}

c10::Dict<std::string, at::Tensor> to_dict(const StateDict& sd) {
  c10::Dict<std::string, at::Tensor> d;
  // Contiguous CPU copies: the pickle must not depend on our memory format.
  for (const auto& [k, v] : sd) d.insert(k, v.detach().to(torch::kCPU).contiguous());
  return d;
}

StateDict from_ivalue_dict(const c10::IValue& v, const std::string& what, const std::string& src) {
  if (!v.isGenericDict()) throw InputError(src, 0, what + " is not a dict");
  StateDict sd;
  for (const auto& e : v.toGenericDict()) {
    if (!e.key().isString()) throw InputError(src, 0, what + " has a non-string key");
    const std::string name = what + "['" + e.key().toStringRef() + "']";
    if (!e.value().isTensor()) throw InputError(src, 0, name + " is not a tensor");
    check_tensor_view(e.value().toTensor(), name, src);
    sd[e.key().toStringRef()] = e.value().toTensor();
  }
  return sd;
}

// 64-bit content hash of everything a checkpoint holds (names, dtypes,
// shapes, bytes, extras), in a fixed order. Not cryptographic: it catches
// corruption (flipped bytes, a torn copy), which the pickle reader does not.
class ContentHash {
 public:
  void bytes(const void* p, size_t n) {
    static const unsigned char kNone = 0;
    const auto* b = p ? static_cast<const unsigned char*>(p) : &kNone;
    size_t i = 0;
    for (; i + 8 <= n; i += 8) {
      uint64_t w;
      std::memcpy(&w, b + i, 8);
      mix(w);
    }
    uint64_t tail = 0;
    if (n > i) std::memcpy(&tail, b + i, n - i);  // (b may be null when n == 0)
    mix(tail ^ (uint64_t(n) << 56));
  }
  void str(const std::string& s) { bytes(s.data(), s.size()); }
  void num(double v) { bytes(&v, sizeof v); }
  void tensor(const torch::Tensor& t) {
    // Tensors read from a file reach here checked (check_tensor_view): a
    // damaged view would otherwise be read past its buffer (fuzz finding).
    auto c = t.detach().to(torch::kCPU).contiguous();
    str(std::string(c10::toString(c.scalar_type())));
    for (auto d : c.sizes()) num(double(d));
    bytes(c.data_ptr(), c.numel() * c.element_size());
  }
  void dict(const std::map<std::string, torch::Tensor>& sd) {
    num(double(sd.size()));
    for (const auto& [k, v] : sd) {
      str(k);
      tensor(v);
    }
  }
  std::string hex() const {
    return fmt::format("{:016x}", static_cast<unsigned long long>(h_));
  }

 private:
  void mix(uint64_t w) {
    h_ ^= w + 0x9e3779b97f4a7c15ULL + (h_ << 6) + (h_ >> 2);
    h_ *= 0x100000001b3ULL;
    h_ ^= h_ >> 29;
  }
  uint64_t h_ = 0xcbf29ce484222325ULL;
};

std::string content_checksum(const Checkpoint& c) {
  ContentHash h;
  h.dict(c.model);
  h.dict(c.ema);
  h.str(c.optimizer);
  h.num(double(c.epoch));
  h.str(c.config_yaml);
  h.dict(c.tensors);
  for (const auto& [k, v] : c.strings) {
    h.str(k);
    h.str(v);
  }
  for (const auto& [k, v] : c.scalars) {
    h.str(k);
    h.num(v);
  }
  return h.hex();
}

}  // namespace

void check_tensor_view(const torch::Tensor& t, const std::string& what, const std::string& src) {
  if (!t.defined() || !t.has_storage()) return;
  const int64_t nbytes = int64_t(t.storage().nbytes());
  if (!view_fits_storage(t.sizes().vec(), t.strides().vec(), t.storage_offset(), int64_t(t.element_size()), nbytes))
    throw InputError(src, 0, "damaged checkpoint: " + what + " (shape " + c10::str(t.sizes()) + ", strides " +
                                 c10::str(t.strides()) + ", storage offset " + std::to_string(t.storage_offset()) +
                                 ") reads outside its storage of " + std::to_string(nbytes) + " bytes");
}

std::vector<char> read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open file");
  return std::vector<char>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

StateDict state_dict(const torch::nn::Module& m) {
  StateDict sd;
  for (const auto& p : m.named_parameters()) sd[p.key()] = p.value().detach();
  for (const auto& b : m.named_buffers()) sd[b.key()] = b.value().detach();
  return sd;
}

std::string state_dict_difference(const torch::nn::Module& m, const StateDict& sd) {
  const StateDict ours = state_dict(m);
  std::vector<std::string> missing, unexpected, shapes;
  for (const auto& [k, v] : ours) {
    auto it = sd.find(k);
    if (it == sd.end())
      missing.push_back(k);
    else if (it->second.sizes() != v.sizes())
      shapes.push_back(k + " (model " + shape_str(v.sizes()) + ", file " + shape_str(it->second.sizes()) + ")");
  }
  for (const auto& [k, v] : sd)
    if (!ours.count(k)) unexpected.push_back(k);
  if (missing.empty() && unexpected.empty() && shapes.empty()) return "";
  auto first = [](const std::vector<std::string>& v) {
    std::string s;
    for (std::size_t i = 0; i < v.size() && i < 5; ++i) s += (i ? ", " : "") + v[i];
    if (v.size() > 5) s += ", ... (" + std::to_string(v.size()) + " in all)";
    return s;
  };
  std::string msg = "state does not fit this model architecture:";
  if (!shapes.empty()) msg += " shape mismatch: " + first(shapes) + ";";
  if (!missing.empty()) msg += " missing: " + first(missing) + ";";
  if (!unexpected.empty()) msg += " unexpected: " + first(unexpected) + ";";
  return msg;
}

void load_state_dict(torch::nn::Module& m, const StateDict& sd) {
  const std::string diff = state_dict_difference(m, sd);
  if (!diff.empty()) throw Error(diff);
  torch::NoGradGuard ng;
  for (auto& p : m.named_parameters()) p.value().copy_(sd.at(p.key()));
  for (auto& b : m.named_buffers()) b.value().copy_(sd.at(b.key()));
}

void save_checkpoint(const std::string& path, const Checkpoint& c) {
  c10::impl::GenericDict d(c10::StringType::get(), c10::AnyType::get());
  d.insert("format", std::string(kCheckpointFormat));
  d.insert("torch_version", compat::torch_version());
  d.insert("model", to_dict(c.model));
  if (!c.ema.empty()) d.insert("ema", to_dict(c.ema));
  if (!c.optimizer.empty()) {
    auto t = torch::empty({int64_t(c.optimizer.size())}, torch::kUInt8);
    std::memcpy(t.data_ptr(), c.optimizer.data(), c.optimizer.size());
    d.insert("optimizer", t);
  }
  d.insert("epoch", c.epoch);
  d.insert("config", c.config_yaml);
  d.insert("tensors", to_dict(StateDict(c.tensors.begin(), c.tensors.end())));
  c10::Dict<std::string, std::string> strings;
  for (const auto& [k, v] : c.strings) strings.insert(k, v);
  d.insert("strings", strings);
  c10::Dict<std::string, double> scalars;
  for (const auto& [k, v] : c.scalars) scalars.insert(k, v);
  d.insert("scalars", scalars);
  d.insert("checksum", content_checksum(c));
  const std::vector<char> bytes = compat::pickle_save(d);
  write_file_atomic(path, std::string(bytes.begin(), bytes.end()));
}

bool is_checkpoint(const c10::IValue& v) {
  if (!v.isGenericDict()) return false;
  auto d = v.toGenericDict();
  auto it = d.find(std::string("format"));
  return it != d.end() && it->value().isString() && it->value().toStringRef() == kCheckpointFormat;
}

static Checkpoint checkpoint_from_ivalue_impl(const c10::IValue& v, const std::string& src);

Checkpoint checkpoint_from_ivalue(const c10::IValue& v, const std::string& src) {
  try {
    return checkpoint_from_ivalue_impl(v, src);
  } catch (const c10::Error& e) {  // a field of the wrong type (toTensor on a string, ...)
    throw InputError(src, 0, std::string("malformed checkpoint: ") + e.what_without_backtrace());
  }
}

static Checkpoint checkpoint_from_ivalue_impl(const c10::IValue& v, const std::string& src) {
  if (!is_checkpoint(v)) throw InputError(src, 0, std::string("not an OmniDist checkpoint (no format tag '") + kCheckpointFormat + "')");
  auto d = v.toGenericDict();
  auto get = [&](const char* k) -> std::optional<c10::IValue> {
    auto it = d.find(std::string(k));
    if (it == d.end()) return std::nullopt;
    return it->value();
  };
  Checkpoint c;
  if (auto m = get("model")) c.model = from_ivalue_dict(*m, "model", src);
  if (auto m = get("ema")) c.ema = from_ivalue_dict(*m, "ema", src);
  if (auto o = get("optimizer")) {
    check_tensor_view(o->toTensor(), "optimizer", src);
    auto t = o->toTensor().contiguous();
    c.optimizer.assign(static_cast<const char*>(t.data_ptr()), size_t(t.numel()));
  }
  if (auto e = get("epoch")) c.epoch = e->toInt();
  if (auto s = get("config")) c.config_yaml = s->toStringRef();
  if (auto t = get("tensors")) {
    auto sd = from_ivalue_dict(*t, "tensors", src);
    c.tensors.insert(sd.begin(), sd.end());
  }
  if (auto s = get("strings"))
    for (const auto& e : s->toGenericDict()) c.strings[e.key().toStringRef()] = e.value().toStringRef();
  if (auto s = get("scalars"))
    for (const auto& e : s->toGenericDict()) c.scalars[e.key().toStringRef()] = e.value().toDouble();
  if (auto s = get("checksum")) {
    const std::string want = s->toStringRef(), got = content_checksum(c);
    if (want != got)
      throw InputError(src, 0, "checkpoint is corrupt: content checksum " + got + " does not match the stored " + want +
                                   " (damaged copy or disk; use another checkpoint)");
  } else {
    spdlog::warn("{}: checkpoint has no content checksum (written by an older version); not verified", src);
  }
  return c;
}

Checkpoint load_checkpoint(const std::string& path) {
  c10::IValue v;
  try {
    v = compat::pickle_load(read_pickle_bytes(path));  // sizes checked before LibTorch allocates them
  } catch (const c10::Error& e) {
    throw InputError(path, 0, std::string("cannot unpickle: ") + e.what_without_backtrace());
  } catch (const omnidist::Error&) {
    throw;
  } catch (const std::exception& e) {  // the zip/pickle readers throw more than c10::Error
    throw InputError(path, 0, std::string("cannot unpickle: ") + e.what());
  }
  return checkpoint_from_ivalue(v, path);
}

void load_model_state(torch::nn::Module& m, const Checkpoint& c, bool use_ema) {
  const StateDict& sd = (use_ema && !c.ema.empty()) ? c.ema : c.model;
  load_state_dict(m, sd);
}

std::string serialize_optimizer(const torch::optim::Optimizer& opt) {
  torch::serialize::OutputArchive ar;
  opt.save(ar);
  std::ostringstream os;
  ar.save_to(os);
  return os.str();
}

void deserialize_optimizer(torch::optim::Optimizer& opt, const std::string& bytes) {
  torch::serialize::InputArchive ar;
  std::istringstream is(bytes);
  ar.load_from(is);
  opt.load(ar);
}

}  // namespace omnidist::model
