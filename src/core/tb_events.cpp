#include "omnidist/core/tb_events.hpp"

#include <unistd.h>

#include <array>
#include <chrono>
#include <cstring>
#include <filesystem>

#include "omnidist/core/atomic_file.hpp"
#include "omnidist/core/error.hpp"

namespace omnidist {

namespace {

const std::array<uint32_t, 256>& crc_table() {
  static const std::array<uint32_t, 256> t = [] {
    std::array<uint32_t, 256> a{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? (c >> 1) ^ 0x82F63B78u : c >> 1;  // reflected Castagnoli
      a[i] = c;
    }
    return a;
  }();
  return t;
}

// Protobuf wire format: key = field << 3 | wire type (0 varint, 1 fixed64,
// 2 length-delimited, 5 fixed32); little-endian fixed fields.
void varint(std::string& out, uint64_t v) {
  while (v >= 0x80) {
    out.push_back(char((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(char(v));
}
void key(std::string& out, int field, int wire) { varint(out, uint64_t(field) << 3 | uint64_t(wire)); }
void fixed64(std::string& out, int field, double v) {
  key(out, field, 1);
  uint64_t u;
  std::memcpy(&u, &v, 8);
  for (int k = 0; k < 8; ++k) out.push_back(char(u >> (8 * k)));
}
void fixed32(std::string& out, int field, float v) {
  key(out, field, 5);
  uint32_t u;
  std::memcpy(&u, &v, 4);
  for (int k = 0; k < 4; ++k) out.push_back(char(u >> (8 * k)));
}
void bytes(std::string& out, int field, const std::string& b) {
  key(out, field, 2);
  varint(out, b.size());
  out += b;
}
void int_field(std::string& out, int field, int64_t v) {
  key(out, field, 0);
  varint(out, uint64_t(v));
}

// Event: 1 wall_time (double), 2 step (int64), 3 file_version, 5 summary.
std::string event(double wall_time, int64_t step, const std::string* summary) {
  std::string e;
  fixed64(e, 1, wall_time);
  int_field(e, 2, step);
  if (summary) bytes(e, 5, *summary);
  return e;
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

uint32_t crc32c(const void* data, size_t n) {
  const auto& t = crc_table();
  const auto* p = static_cast<const unsigned char*>(data);
  uint32_t c = 0xFFFFFFFFu;
  for (size_t i = 0; i < n; ++i) c = t[(c ^ p[i]) & 0xff] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

uint32_t masked_crc32c(const void* data, size_t n) {
  const uint32_t c = crc32c(data, n);
  return ((c >> 15) | (c << 17)) + 0xa282ead8u;
}

std::string tfrecord_frame(const std::string& payload) {
  std::string out;
  const uint64_t len = payload.size();
  char lb[8];
  for (int k = 0; k < 8; ++k) lb[k] = char(len >> (8 * k));
  auto put32 = [&](uint32_t v) {
    for (int k = 0; k < 4; ++k) out.push_back(char(v >> (8 * k)));
  };
  out.append(lb, 8);
  put32(masked_crc32c(lb, 8));
  out += payload;
  put32(masked_crc32c(payload.data(), payload.size()));
  return out;
}

std::string tb_event_file_version(double wall_time) {
  std::string e;
  fixed64(e, 1, wall_time);
  bytes(e, 3, "brain.Event:2");
  return e;
}

std::string tb_event_scalar(double wall_time, int64_t step, const std::string& tag, float value) {
  std::string v;  // Summary.Value: 1 tag, 2 simple_value
  bytes(v, 1, tag);
  fixed32(v, 2, value);
  std::string s;  // Summary: 1 repeated value
  bytes(s, 1, v);
  return event(wall_time, step, &s);
}

std::string tb_event_image(double wall_time, int64_t step, const std::string& tag, const std::string& encoded,
                           int height, int width, int colorspace) {
  std::string img;  // Summary.Image: 1 height, 2 width, 3 colorspace, 4 encoded_image_string
  int_field(img, 1, height);
  int_field(img, 2, width);
  int_field(img, 3, colorspace);
  bytes(img, 4, encoded);
  std::string v;  // Summary.Value: 1 tag, 4 image
  bytes(v, 1, tag);
  bytes(v, 4, img);
  std::string s;
  bytes(s, 1, v);
  return event(wall_time, step, &s);
}

TbWriter::TbWriter(const std::string& dir) {
  make_dirs(dir);
  char host[256] = "localhost";
  gethostname(host, sizeof host - 1);
  const double t = now_s();
  // TensorBoard's name: events.out.tfevents.<seconds>.<host>; pid keeps two writers apart.
  path_ = (std::filesystem::path(dir) / ("events.out.tfevents." + std::to_string(static_cast<long long>(t)) + "." +
                                         host + "." + std::to_string(getpid())))
              .string();
  f_ = std::fopen(path_.c_str(), "ab");
  if (!f_) throw InputError(path_, 0, "cannot open TensorBoard event file for writing");
  write(tb_event_file_version(t));
  flush();
}

TbWriter::~TbWriter() {
  if (f_) std::fclose(f_);
}

void TbWriter::write(const std::string& ev) {
  const std::string rec = tfrecord_frame(ev);
  if (std::fwrite(rec.data(), 1, rec.size(), f_) != rec.size())
    throw InputError(path_, 0, "write to TensorBoard event file failed");
}

void TbWriter::scalar(const std::string& tag, double value, int64_t step) {
  write(tb_event_scalar(now_s(), step, tag, static_cast<float>(value)));
}

void TbWriter::image(const std::string& tag, const std::string& encoded, int height, int width, int64_t step,
                     int colorspace) {
  write(tb_event_image(now_s(), step, tag, encoded, height, width, colorspace));
}

void TbWriter::flush() { std::fflush(f_); }

}  // namespace omnidist
