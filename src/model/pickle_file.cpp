#include "omnidist/model/pickle_file.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>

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

// Length-prefixed arguments of the pickle opcodes LibTorch's unpickler reads
// must fit in what is left of data.pkl, memo indices in its length. Other opcodes are left to LibTorch
// (it refuses those it does not know).
void check_pickle_stream(const Bytes& b, const std::string& src) {
  uint64_t i = 0;
  auto need = [&](uint64_t len, const char* what) {
    if (!b.has(i, len)) throw InputError(src, 0, std::string("damaged pickle: ") + what + " runs past data.pkl");
  };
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
        for (int line = 0; line < 2; ++line) {
          const void* nl = b.has(i, 1) ? std::memchr(b.p + i, '\n', size_t(b.n - i)) : nullptr;
          if (!nl) throw InputError(src, 0, "damaged pickle: GLOBAL without its names");
          i = uint64_t(static_cast<const unsigned char*>(nl) - b.p) + 1;
        }
        continue;
      }
      case '.': return;  // STOP
      default: continue;  // no argument, or unknown (LibTorch decides)
    }
    if (fixed) {
      need(fixed, "an argument");
      // LibTorch sizes its memo table by the index: LONG_BINPUT 1952673544
      // asks for 31 GB. A stream of n bytes cannot hold more than n entries.
      if (op == 'r' && b.le(i, 4) > b.n) throw InputError(src, 0, "damaged pickle: memo index beyond the stream");
      i += fixed;
      continue;
    }
    need(lenw, "a length");
    const uint64_t len = b.le(i, int(lenw));
    i += lenw;
    need(len, "a string or number");
    i += len;
  }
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
  if ((entries == 0xFFFF || cd_size == 0xFFFFFFFFull || cd_off == 0xFFFFFFFFull) && eocd >= 20 &&
      b.le(eocd - 20, 4) == 0x07064b50) {  // zip64 locator → zip64 end record
    const uint64_t z = b.le(eocd - 20 + 8, 8);
    if (!b.has(z, 56) || b.le(z, 4) != 0x06064b50) throw InputError(src, 0, "damaged zip64 directory");
    entries = b.le(z + 32, 8);
    cd_size = b.le(z + 40, 8);
    cd_off = b.le(z + 48, 8);
  }
  if (!b.has(cd_off, cd_size)) throw InputError(src, 0, "damaged zip archive: central directory outside the file");
  uint64_t e = cd_off;
  bool found_pkl = false;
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
    if (name.size() >= 8 && name.compare(name.size() - 8, 8, "data.pkl") == 0) {
      check_pickle_stream(Bytes{b.p + data, usize}, src);
      found_pkl = true;
    }
    e += 46 + name_len + extra_len + comment_len;
  }
  if (!found_pkl) throw InputError(src, 0, "zip archive without data.pkl (not written by torch.save)");
}

std::vector<char> read_pickle_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open file");
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  check_pickle_bytes(bytes, path);
  return bytes;
}

}  // namespace omnidist::model
