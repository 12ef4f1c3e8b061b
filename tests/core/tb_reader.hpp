#pragma once
// An independent TensorBoard event-file reader for the tests: TFRecord framing
// checked with a bitwise CRC-32C (no table, unlike the writer) and the Event /
// Summary protobufs decoded field by field from the wire format. Only what the
// tests need; unknown fields are skipped by wire type.
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace tbtest {

inline uint32_t crc32c_bitwise(const std::string& s) {
  uint32_t crc = 0xFFFFFFFFu;
  for (unsigned char byte : s) {
    crc ^= byte;
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0x82F63B78u & (0u - (crc & 1u)));
  }
  return ~crc;
}
inline uint32_t masked(uint32_t c) { return ((c >> 15) | (c << 17)) + 0xa282ead8u; }

struct Value {
  std::string tag;
  bool has_simple = false;
  float simple = 0;
  bool has_image = false;
  int64_t height = 0, width = 0, colorspace = 0;
  std::string encoded;
};
struct Event {
  double wall_time = 0;
  int64_t step = 0;
  std::string file_version;
  std::vector<Value> values;
};

struct Cursor {
  const std::string& s;
  size_t p = 0;
  bool done() const { return p >= s.size(); }
  uint64_t varint() {
    uint64_t v = 0;
    for (int shift = 0;; shift += 7) {
      if (p >= s.size() || shift > 63) throw std::runtime_error("bad varint");
      const auto b = static_cast<unsigned char>(s[p++]);
      v |= uint64_t(b & 0x7f) << shift;
      if (!(b & 0x80)) return v;
    }
  }
  uint64_t fixed(int n) {
    if (p + n > s.size()) throw std::runtime_error("truncated fixed field");
    uint64_t v = 0;
    for (int k = 0; k < n; ++k) v |= uint64_t(static_cast<unsigned char>(s[p + k])) << (8 * k);
    p += n;
    return v;
  }
  std::string bytes() {
    const uint64_t n = varint();
    if (p + n > s.size()) throw std::runtime_error("truncated bytes field");
    std::string b = s.substr(p, n);
    p += n;
    return b;
  }
  void skip(int wire) {
    if (wire == 0) varint();
    else if (wire == 1) fixed(8);
    else if (wire == 5) fixed(4);
    else if (wire == 2) bytes();
    else throw std::runtime_error("unknown wire type");
  }
};

inline Value parse_value(const std::string& b) {
  Value v;
  Cursor c{b};
  while (!c.done()) {
    const uint64_t k = c.varint();
    const int f = int(k >> 3), w = int(k & 7);
    if (f == 1 && w == 2) v.tag = c.bytes();
    else if (f == 2 && w == 5) {
      const uint32_t u = uint32_t(c.fixed(4));
      std::memcpy(&v.simple, &u, 4);
      v.has_simple = true;
    } else if (f == 4 && w == 2) {
      v.has_image = true;
      std::string ib = c.bytes();
      Cursor ic{ib};
      while (!ic.done()) {
        const uint64_t ik = ic.varint();
        const int iff = int(ik >> 3), iw = int(ik & 7);
        if (iff == 1 && iw == 0) v.height = int64_t(ic.varint());
        else if (iff == 2 && iw == 0) v.width = int64_t(ic.varint());
        else if (iff == 3 && iw == 0) v.colorspace = int64_t(ic.varint());
        else if (iff == 4 && iw == 2) v.encoded = ic.bytes();
        else ic.skip(iw);
      }
    } else c.skip(w);
  }
  return v;
}

inline Event parse_event(const std::string& b) {
  Event e;
  Cursor c{b};
  while (!c.done()) {
    const uint64_t k = c.varint();
    const int f = int(k >> 3), w = int(k & 7);
    if (f == 1 && w == 1) {
      const uint64_t u = c.fixed(8);
      std::memcpy(&e.wall_time, &u, 8);
    } else if (f == 2 && w == 0) e.step = int64_t(c.varint());
    else if (f == 3 && w == 2) e.file_version = c.bytes();
    else if (f == 5 && w == 2) {
      std::string sb = c.bytes();
      Cursor sc{sb};
      while (!sc.done()) {
        const uint64_t sk = sc.varint();
        if ((sk >> 3) == 1 && (sk & 7) == 2) e.values.push_back(parse_value(sc.bytes()));
        else sc.skip(int(sk & 7));
      }
    } else c.skip(w);
  }
  return e;
}

/// Every record of the file; throws on a bad length or data CRC.
inline std::vector<Event> read_events(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::string s = ss.str();
  std::vector<Event> out;
  size_t p = 0;
  auto u32 = [&](size_t at) {
    uint32_t v = 0;
    for (int k = 0; k < 4; ++k) v |= uint32_t(static_cast<unsigned char>(s[at + k])) << (8 * k);
    return v;
  };
  while (p < s.size()) {
    if (p + 12 > s.size()) throw std::runtime_error("truncated record header");
    const std::string lenb = s.substr(p, 8);
    uint64_t len = 0;
    for (int k = 0; k < 8; ++k) len |= uint64_t(static_cast<unsigned char>(lenb[k])) << (8 * k);
    if (u32(p + 8) != masked(crc32c_bitwise(lenb))) throw std::runtime_error("length CRC mismatch");
    if (p + 12 + len + 4 > s.size()) throw std::runtime_error("truncated record");
    const std::string data = s.substr(p + 12, len);
    if (u32(p + 12 + len) != masked(crc32c_bitwise(data))) throw std::runtime_error("data CRC mismatch");
    out.push_back(parse_event(data));
    p += 12 + len + 4;
  }
  return out;
}

}  // namespace tbtest
