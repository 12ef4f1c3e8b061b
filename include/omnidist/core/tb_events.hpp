#pragma once
// TensorBoard event files (events.out.tfevents.*) without TensorFlow or a
// protoc step: TFRecord framing (uint64 length, masked CRC32C of the length,
// data, masked CRC32C of the data) around hand-encoded `Event` protobufs
// (wall_time, step, file_version, summary.value{tag, simple_value, image}).
// `tensorboard --logdir runs` reads them.
//
//   TbWriter tb("runs/exp");            // runs/exp/events.out.tfevents.<time>.<host>
//   tb.scalar("metrics/map50", 0.41, /*step=*/3);
//   tb.image("val_batch0_pred", png_bytes, h, w, 3);
//   tb.flush();
#include <cstdint>
#include <cstdio>
#include <string>

namespace omnidist {

/// CRC-32C (Castagnoli), table driven.
uint32_t crc32c(const void* data, size_t n);
/// TFRecord's mask: rotate right by 15, add 0xa282ead8.
uint32_t masked_crc32c(const void* data, size_t n);

/// One TFRecord record around `payload`.
std::string tfrecord_frame(const std::string& payload);
/// Event protobufs (serialised).
std::string tb_event_file_version(double wall_time);
std::string tb_event_scalar(double wall_time, int64_t step, const std::string& tag, float value);
/// `encoded`: PNG or JPEG bytes; colorspace 3 = RGB.
std::string tb_event_image(double wall_time, int64_t step, const std::string& tag, const std::string& encoded,
                           int height, int width, int colorspace);

/// Appends events to a new file in `dir` (created). Unlike our other files it
/// is an append-only stream, as TensorBoard expects (it tails the file), so it
/// is flushed after each write rather than replaced atomically.
class TbWriter {
 public:
  explicit TbWriter(const std::string& dir);
  ~TbWriter();
  TbWriter(const TbWriter&) = delete;
  TbWriter& operator=(const TbWriter&) = delete;
  void scalar(const std::string& tag, double value, int64_t step);
  void image(const std::string& tag, const std::string& encoded, int height, int width, int64_t step,
             int colorspace = 3);
  void flush();
  const std::string& path() const { return path_; }

 private:
  void write(const std::string& event);
  std::string path_;
  std::FILE* f_ = nullptr;
};

}  // namespace omnidist
