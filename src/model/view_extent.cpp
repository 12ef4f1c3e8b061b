#include "omnidist/model/view_extent.hpp"

#include <limits>

namespace omnidist::model {
namespace {
using i128 = __int128;
bool in_int64(i128 v) {
  return v >= i128(std::numeric_limits<int64_t>::min()) && v <= i128(std::numeric_limits<int64_t>::max());
}
}  // namespace

std::optional<ByteRange> view_byte_range(const std::vector<int64_t>& sizes, const std::vector<int64_t>& strides,
                                         int64_t storage_offset, int64_t element_size) {
  if (sizes.size() != strides.size() || element_size < 1) return std::nullopt;
  for (int64_t s : sizes)
    if (s < 0) return std::nullopt;
  for (int64_t s : sizes)
    if (s == 0) return ByteRange{};
  // Lowest and highest element index. Each span is below 2^126 in magnitude
  // and both ends stay in int64 (or we stop), so no sum wraps 128 bits.
  i128 lo = storage_offset, hi = storage_offset;
  for (std::size_t d = 0; d < sizes.size(); ++d) {
    const i128 span = i128(sizes[d] - 1) * strides[d];
    (span < 0 ? lo : hi) += span;
    if (!in_int64(lo) || !in_int64(hi)) return std::nullopt;
  }
  const i128 begin = lo * element_size, end = (hi + 1) * element_size;
  if (!in_int64(begin) || !in_int64(end)) return std::nullopt;
  return ByteRange{int64_t(begin), int64_t(end)};
}

bool view_fits_storage(const std::vector<int64_t>& sizes, const std::vector<int64_t>& strides,
                       int64_t storage_offset, int64_t element_size, int64_t storage_nbytes) {
  const auto r = view_byte_range(sizes, strides, storage_offset, element_size);
  if (!r) return false;
  if (r->begin == r->end) return true;  // no elements: reads nothing
  return r->begin >= 0 && r->end <= storage_nbytes;
}

}  // namespace omnidist::model
