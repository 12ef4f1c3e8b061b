#pragma once
// The bytes of its storage a strided tensor view reads. A torch.save file
// states each tensor's storage (element count), offset, sizes and strides
// separately, and LibTorch's unpickler sets them on the tensor without
// checking them against each other: a damaged file can describe a view that
// reads outside its storage. The checkpoint reader refuses such views
// (check_tensor_view, model/checkpoint.hpp) before anything reads them.
// LibTorch replaces a negative stride when it builds the tensor, so views
// from a file arrive with strides >= 0; the range here is exact for any sign.
//
//   view_byte_range({2, 3}, {3, -1}, 2, 4)   // {0, 24}: elements 0..5
//   view_fits_storage({2, 3}, {3, 1}, 2, 4, 24)   // false: elements 2..7
#include <cstdint>
#include <optional>
#include <vector>

namespace omnidist::model {

/// Bytes [begin, end) relative to the start of a storage.
struct ByteRange {
  int64_t begin = 0, end = 0;
  bool operator==(const ByteRange& o) const { return begin == o.begin && end == o.end; }
};

/// The bytes a view reads: sizes and strides per dimension and the storage
/// offset in elements of `element_size` bytes; from its lowest element
/// (offset plus every negative stride's span) to the end of its highest
/// (offset plus every positive one). A view with a zero-size dimension reads
/// nothing: {0, 0}. Computed exactly (128-bit), so sizes and strides whose
/// products wrap int64 cannot fold back into range. nullopt: no view at all
/// (sizes and strides of different lengths, a negative size, an
/// element_size < 1) or a range beyond int64 (no storage is that large).
std::optional<ByteRange> view_byte_range(const std::vector<int64_t>& sizes, const std::vector<int64_t>& strides,
                                         int64_t storage_offset, int64_t element_size);

/// Whether that view lies inside a storage of `storage_nbytes` bytes
/// (view_byte_range within [0, storage_nbytes]); an empty view always does.
bool view_fits_storage(const std::vector<int64_t>& sizes, const std::vector<int64_t>& strides,
                       int64_t storage_offset, int64_t element_size, int64_t storage_nbytes);

}  // namespace omnidist::model
