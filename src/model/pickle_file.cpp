#include "omnidist/model/pickle_file.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <map>
#include <memory>

#include "omnidist/core/error.hpp"

namespace omnidist::model {
namespace {

struct Bytes {
  const unsigned char* p;
  uint64_t n;
  bool has(uint64_t off, uint64_t len) const { return off <= n && len <= n - off; }
  uint64_t le(uint64_t off, int width) const {  // little-endian; caller checked has()
    uint64_t v = 0;
    for (int k = width - 1; k >= 0; --k) v = (v << 8) | p[off + uint64_t(k)];
    return v;
  }
};

// Zip64 extended information (extra field 0x0001) for the fields that are 0xFFFFFFFF.
void zip64_sizes(const Bytes& b, uint64_t extra, uint64_t extra_len, uint64_t& usize, uint64_t& csize,
                 uint64_t& offset) {
  uint64_t e = extra;
  while (e + 4 <= extra + extra_len) {
    const uint64_t id = b.le(e, 2), len = b.le(e + 2, 2);
    if (e + 4 + len > extra + extra_len) return;
    if (id == 1) {
      uint64_t q = e + 4;
      auto take = [&](uint64_t& field) {
        if (field == 0xFFFFFFFFull && q + 8 <= e + 4 + len) {
          field = b.le(q, 8);
          q += 8;
        }
      };
      take(usize);
      take(csize);
      take(offset);
      return;
    }
    e += 4 + len;
  }
}

// What a persistent id ('storage', torch.XStorage, key, location, numel)
// declares: LibTorch sizes the storage by numel but fills it from the record
// data/<key>, whatever that record's length (a 4-byte record declared as one
// long was read as 8 bytes; fuzz finding).
struct StorageRef {
  std::string key, type;
  int64_t numel = 0;
};

int64_t storage_element_size(const std::string& type) {  // 0: unknown (LibTorch decides)
  static const std::pair<const char*, int64_t> kSizes[] = {
      {"torch FloatStorage", 4}, {"torch DoubleStorage", 8}, {"torch HalfStorage", 2},
      {"torch BFloat16Storage", 2}, {"torch LongStorage", 8}, {"torch IntStorage", 4},
      {"torch ShortStorage", 2}, {"torch CharStorage", 1}, {"torch ByteStorage", 1},
      {"torch BoolStorage", 1}, {"torch ComplexFloatStorage", 8}, {"torch ComplexDoubleStorage", 16},
      {"torch QInt8Storage", 1}, {"torch QUInt8Storage", 1}, {"torch QInt32Storage", 4}};
  for (const auto& [name, size] : kSizes)
    if (type == name) return size;
  return 0;
}

// Just enough of a pickle machine to see the persistent ids: strings, ints,
// globals, marks, tuples and the memo; every other value is opaque.
struct PickleValue {
  enum Kind { kOther, kMark, kStr, kInt, kGlobal, kTuple } kind = kOther;
  std::string s;
  int64_t i = 0;
  std::shared_ptr<const std::vector<PickleValue>> items;
  static PickleValue of(Kind k, std::string text = {}, int64_t n = 0) {
    PickleValue v;
    v.kind = k;
    v.s = std::move(text);
    v.i = n;
    return v;
  }
};

class StorageScan {
 public:
  void push(PickleValue v) { stack_.push_back(std::move(v)); }
  void other() { push({}); }
  PickleValue pop() {
    if (stack_.empty()) return {};
    auto v = std::move(stack_.back());
    stack_.pop_back();
    return v;
  }
  std::vector<PickleValue> pop_to_mark() {
    std::vector<PickleValue> out;
    while (!stack_.empty() && stack_.back().kind != PickleValue::kMark) out.push_back(pop());
    if (!stack_.empty()) stack_.pop_back();
    std::reverse(out.begin(), out.end());
    return out;
  }
  void tuple(std::vector<PickleValue> items) {
    PickleValue t;
    t.kind = PickleValue::kTuple;
    t.items = std::make_shared<const std::vector<PickleValue>>(std::move(items));
    push(std::move(t));
  }
  void tuple_of(int n) {
    std::vector<PickleValue> items(static_cast<size_t>(n));
    for (int k = n - 1; k >= 0; --k) items[size_t(k)] = pop();
    tuple(std::move(items));
  }
  void put(uint64_t idx) { memo_[idx] = stack_.empty() ? PickleValue{} : stack_.back(); }
  void get(uint64_t idx) {
    auto it = memo_.find(idx);
    push(it == memo_.end() ? PickleValue{} : it->second);
  }
  void persistent_id() {
    const auto t = pop();
    other();
    if (t.kind != PickleValue::kTuple || t.items->size() < 5) return;
    const auto& v = *t.items;
    if (v[0].kind == PickleValue::kStr && v[0].s == "storage" && v[1].kind == PickleValue::kGlobal &&
        v[2].kind == PickleValue::kStr && v[4].kind == PickleValue::kInt)
      storages.push_back({v[2].s, v[1].s, v[4].i});
  }
  std::vector<StorageRef> storages;

 private:
  std::vector<PickleValue> stack_;
  std::map<uint64_t, PickleValue> memo_;
};

int64_t signed_le(const Bytes& b, uint64_t off, uint64_t width) {  // LONG1 / BININT: two's complement
  if (width == 0) return 0;
  if (width > 8) return INT64_MAX;  // beyond int64: no storage is that large
  uint64_t v = b.le(off, int(width));
  if (width < 8 && (v >> (8 * width - 1)) & 1) v |= ~uint64_t(0) << (8 * width);
  return int64_t(v);
}

// Length-prefixed arguments of the pickle opcodes LibTorch's unpickler reads
// must fit in what is left of data.pkl, memo indices in its length. Other
// opcodes are left to LibTorch (it refuses those it does not know). Returns
// the storages the persistent ids declare.
std::vector<StorageRef> check_pickle_stream(const Bytes& b, const std::string& src) {
  uint64_t i = 0;
  auto need = [&](uint64_t len, const char* what) {
    if (!b.has(i, len)) throw InputError(src, 0, std::string("damaged pickle: ") + what + " runs past data.pkl");
  };
  StorageScan vm;
  while (i < b.n) {
    const unsigned char op = b.p[i++];
    uint64_t fixed = 0, lenw = 0;  // fixed-size argument, or width of a length prefix
    switch (op) {
      case 0x80: case 'K': case 'q': case 'h': fixed = 1; break;  // PROTO BININT1 BINPUT BINGET
      case 'M': fixed = 2; break;                                 // BININT2
      case 'J': case 'r': case 'j': fixed = 4; break;             // BININT LONG_BINPUT LONG_BINGET
      case 'G': case 0x95: fixed = 8; break;                      // BINFLOAT FRAME
      case 0x8a: case 0x8c: case 'U': case 'C': lenw = 1; break;  // LONG1 SHORT_BINUNICODE SHORT_BINSTRING SHORT_BINBYTES
      case 0x8b: case 'X': case 'T': case 'B': lenw = 4; break;   // LONG4 BINUNICODE BINSTRING BINBYTES
      case 0x8d: case 0x8e: lenw = 8; break;                      // BINUNICODE8 BINBYTES8
      case 'c': {                                                 // GLOBAL module\nname\n
        std::string name;
        for (int line = 0; line < 2; ++line) {
          const void* nl = b.has(i, 1) ? std::memchr(b.p + i, '\n', size_t(b.n - i)) : nullptr;
          if (!nl) throw InputError(src, 0, "damaged pickle: GLOBAL without its names");
          const uint64_t end = uint64_t(static_cast<const unsigned char*>(nl) - b.p);
          name += (line ? " " : "") + std::string(reinterpret_cast<const char*>(b.p + i), size_t(end - i));
          i = end + 1;
        }
        vm.push(PickleValue::of(PickleValue::kGlobal, name));
        continue;
      }
      case '.': return std::move(vm.storages);  // STOP
      case '(': vm.push(PickleValue::of(PickleValue::kMark)); continue;
      case 't': vm.tuple(vm.pop_to_mark()); continue;
      case ')': vm.tuple({}); continue;
      case 0x85: vm.tuple_of(1); continue;
      case 0x86: vm.tuple_of(2); continue;
      case 0x87: vm.tuple_of(3); continue;
      case 'Q': vm.persistent_id(); continue;             // BINPERSID
      case 'R': vm.pop(); vm.pop(); vm.other(); continue;  // REDUCE
      case 'b': case 'a': case '0': vm.pop(); continue;    // BUILD APPEND POP
      case 's': vm.pop(); vm.pop(); continue;              // SETITEM
      case 'u': case 'e': case '1': vm.pop_to_mark(); continue;  // SETITEMS APPENDS POP_MARK
      default: vm.other(); continue;  // no argument (a value), or unknown (LibTorch decides)
    }
    if (fixed) {
      need(fixed, "an argument");
      // LibTorch sizes its memo table by the index: LONG_BINPUT 1952673544
      // asks for 31 GB. A stream of n bytes cannot hold more than n entries.
      if (op == 'r' && b.le(i, 4) > b.n) throw InputError(src, 0, "damaged pickle: memo index beyond the stream");
      if (op == 'q' || op == 'r') vm.put(b.le(i, int(fixed)));
      else if (op == 'h' || op == 'j') vm.get(b.le(i, int(fixed)));
      else if (op == 'K' || op == 'M') vm.push(PickleValue::of(PickleValue::kInt, "", int64_t(b.le(i, int(fixed)))));
      else if (op == 'J') vm.push(PickleValue::of(PickleValue::kInt, "", signed_le(b, i, 4)));
      else if (op == 'G') vm.other();
      i += fixed;
      continue;
    }
    need(lenw, "a length");
    const uint64_t len = b.le(i, int(lenw));
    i += lenw;
    need(len, "a string or number");
    if (op == 0x8a) vm.push(PickleValue::of(PickleValue::kInt, "", signed_le(b, i, len)));
    else if (op == 'X' || op == 0x8c || op == 0x8d || op == 'T' || op == 'U')
      vm.push(PickleValue::of(PickleValue::kStr, std::string(reinterpret_cast<const char*>(b.p + i), size_t(len))));
    else vm.other();
    i += len;
  }
  return std::move(vm.storages);
}

}  // namespace

void check_pickle_bytes(const std::vector<char>& bytes, const std::string& src) {
  const Bytes b{reinterpret_cast<const unsigned char*>(bytes.data()), uint64_t(bytes.size())};
  if (!b.has(0, 4) || b.le(0, 4) != 0x04034b50)
    throw InputError(src, 0, "not a torch.save zip archive (legacy or damaged file; re-save it with torch.save)");
  // End of central directory: the last 22+ bytes (a comment may follow it).
  uint64_t eocd = UINT64_MAX;
  for (uint64_t k = b.n >= 22 ? b.n - 22 : 0, stop = b.n > 65557 ? b.n - 65557 : 0;; --k) {
    if (b.has(k, 22) && b.le(k, 4) == 0x06054b50) {
      eocd = k;
      break;
    }
    if (k == stop) break;
  }
  if (eocd == UINT64_MAX) throw InputError(src, 0, "damaged zip archive: no central directory (truncated file?)");
  uint64_t entries = b.le(eocd + 10, 2), cd_size = b.le(eocd + 12, 4), cd_off = b.le(eocd + 16, 4);
  // A zip64 locator → the zip64 end record, whose fields LibTorch's miniz then
  // takes for all three (not only those at 0xFFFF...): check what it will read.
  if (eocd >= 20 && b.le(eocd - 20, 4) == 0x07064b50) {
    const uint64_t z = b.le(eocd - 20 + 8, 8);
    if (!b.has(z, 56) || b.le(z, 4) != 0x06064b50) throw InputError(src, 0, "damaged zip64 directory");
    entries = b.le(z + 32, 8);
    cd_size = b.le(z + 40, 8);
    cd_off = b.le(z + 48, 8);
  }
  if (!b.has(cd_off, cd_size)) throw InputError(src, 0, "damaged zip archive: central directory outside the file");
  uint64_t e = cd_off;
  bool found_pkl = false;
  std::string pkl_dir;                       // "archive/" of "archive/data.pkl"
  std::map<std::string, uint64_t> records;   // name → stored length
  std::vector<StorageRef> storages;
  for (uint64_t k = 0; k < entries; ++k) {
    if (!b.has(e, 46) || b.le(e, 4) != 0x02014b50) throw InputError(src, 0, "damaged zip archive: bad directory entry");
    const uint64_t method = b.le(e + 10, 2), name_len = b.le(e + 28, 2), extra_len = b.le(e + 30, 2),
                   comment_len = b.le(e + 32, 2);
    uint64_t csize = b.le(e + 20, 4), usize = b.le(e + 24, 4), off = b.le(e + 42, 4);
    if (!b.has(e + 46, name_len + extra_len + comment_len))
      throw InputError(src, 0, "damaged zip archive: directory entry runs past the file");
    zip64_sizes(b, e + 46 + name_len, extra_len, usize, csize, off);
    const std::string name(reinterpret_cast<const char*>(b.p + e + 46), size_t(name_len));
    // torch.save stores records uncompressed: a record can never be larger than the file.
    if (method != 0 || usize != csize)
      throw InputError(src, 0, "zip record '" + name + "' is compressed (torch.save never does that)");
    if (!b.has(off, 30) || b.le(off, 4) != 0x04034b50)
      throw InputError(src, 0, "damaged zip archive: record '" + name + "' has no local header");
    const uint64_t data = off + 30 + b.le(off + 26, 2) + b.le(off + 28, 2);
    if (!b.has(data, usize)) throw InputError(src, 0, "damaged zip archive: record '" + name + "' runs past the file");
    records[name] = usize;
    if (name.size() >= 8 && name.compare(name.size() - 8, 8, "data.pkl") == 0) {
      storages = check_pickle_stream(Bytes{b.p + data, usize}, src);
      pkl_dir = name.substr(0, name.size() - 8);
      found_pkl = true;
    }
    e += 46 + name_len + extra_len + comment_len;
  }
  if (!found_pkl) throw InputError(src, 0, "zip archive without data.pkl (not written by torch.save)");
  for (const auto& st : storages) {
    const int64_t es = storage_element_size(st.type);
    if (es == 0) continue;
    auto it = records.find(pkl_dir + "data/" + st.key);
    if (it == records.end()) throw InputError(src, 0, "damaged checkpoint: storage '" + st.key + "' has no record");
    if (st.numel < 0 || uint64_t(st.numel) > it->second / uint64_t(es))
      throw InputError(src, 0, "damaged checkpoint: storage '" + st.key + "' declares " + std::to_string(st.numel) +
                                   " elements of " + std::to_string(es) + " bytes but its record holds " +
                                   std::to_string(it->second) + " bytes");
  }
}

std::vector<char> read_pickle_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open file");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  check_pickle_bytes(bytes, path);
  return bytes;
}

}  // namespace omnidist::model
