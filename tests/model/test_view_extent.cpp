// The bytes a strided view reads (model/view_extent.hpp), hand-computed:
// elements offset + Σ i_d·stride_d for 0 <= i_d < size_d, times the element size.
#include <catch2/catch.hpp>

#include <cstdint>
#include <limits>

#include "omnidist/model/view_extent.hpp"

using omnidist::model::ByteRange;
using omnidist::model::view_byte_range;
using omnidist::model::view_fits_storage;

namespace {
constexpr int64_t kMax = std::numeric_limits<int64_t>::max();
constexpr int64_t kMin = std::numeric_limits<int64_t>::min();
}  // namespace

TEST_CASE("a view's byte range: contiguous, offset, broadcast, scalar", "[model][checkpoint][view]") {
  CHECK(view_byte_range({2, 3}, {3, 1}, 0, 4) == ByteRange{0, 24});       // elements 0..5
  CHECK(view_byte_range({2, 3}, {3, 1}, 2, 4) == ByteRange{8, 32});       // elements 2..7
  CHECK(view_byte_range({2, 3}, {0, 1}, 1, 4) == ByteRange{4, 16});       // 1 2 3 / 1 2 3
  CHECK(view_byte_range({3, 2}, {1, 3}, 0, 8) == ByteRange{0, 48});       // transposed: 0 3 / 1 4 / 2 5
  CHECK(view_byte_range({}, {}, 5, 8) == ByteRange{40, 48});              // 0-dim: element 5
  CHECK(view_byte_range({1, 1}, {kMax, kMin}, 3, 2) == ByteRange{6, 8});  // size-1 dims never step
  CHECK(view_fits_storage({2, 3}, {3, 1}, 2, 4, 32));                     // ends exactly at the end
  CHECK_FALSE(view_fits_storage({2, 3}, {3, 1}, 2, 4, 28));
  CHECK_FALSE(view_fits_storage({3}, {1}, -1, 4, 100));                   // elements -1..1
}

TEST_CASE("a view's byte range with negative strides starts below its offset", "[model][checkpoint][view]") {
  // [2, 3], strides [3, -1], offset 2: 2 1 0 / 5 4 3.
  CHECK(view_byte_range({2, 3}, {3, -1}, 2, 4) == ByteRange{0, 24});
  CHECK(view_fits_storage({2, 3}, {3, -1}, 2, 4, 24));
  // Offset 0: -2 -1 0 / 1 2 3, two elements before the storage. The last
  // element offset + Σ(size - 1)·stride = 1 alone would say 8 bytes suffice.
  CHECK(view_byte_range({2, 3}, {3, -1}, 0, 4) == ByteRange{-8, 16});
  CHECK_FALSE(view_fits_storage({2, 3}, {3, -1}, 0, 4, 1 << 20));
  // [2, 2], strides [4, -3], offset 3: 3 0 / 7 4. Offset + Σ(size - 1)·stride
  // is 4, but the highest element is 3 + 4 = 7: 32 bytes, not 20.
  CHECK(view_byte_range({2, 2}, {4, -3}, 3, 4) == ByteRange{0, 32});
  CHECK_FALSE(view_fits_storage({2, 2}, {4, -3}, 3, 4, 20));
  // Every dimension reversed: [2, 2], strides [-2, -1], offset 3: 3 2 / 1 0.
  CHECK(view_byte_range({2, 2}, {-2, -1}, 3, 1) == ByteRange{0, 4});
}

TEST_CASE("a view with a zero-size dimension reads nothing", "[model][checkpoint][view]") {
  CHECK(view_byte_range({0}, {1}, 0, 4) == ByteRange{0, 0});
  CHECK(view_byte_range({3, 0, 2}, {kMax, 1, kMin}, kMax, 8) == ByteRange{0, 0});
  CHECK(view_fits_storage({0, 3}, {1, 1}, 1000, 4, 0));  // any offset: no element is read
}

TEST_CASE("a view's byte range never wraps int64", "[model][checkpoint][view]") {
  // Stride 2^62 over floats: the highest element 2^62 + 2 ends at byte
  // 2^64 + 12, which 64-bit arithmetic wraps to 12 (inside 24 bytes).
  const int64_t s = int64_t(1) << 62;
  CHECK(uint64_t(s + 3) * 4u == 12u);
  CHECK_FALSE(view_byte_range({2, 3}, {s, 1}, 0, 4));
  CHECK_FALSE(view_fits_storage({2, 3}, {s, 1}, 0, 4, 24));
  // (size - 1)·stride alone beyond int64: (2^33 - 1)·2^31 ≈ 2^64.
  CHECK_FALSE(view_byte_range({int64_t(1) << 33}, {int64_t(1) << 31}, 0, 1));
  // Negative: 2·(-2^62) elements below the start, -2^63·4 bytes.
  CHECK_FALSE(view_byte_range({3}, {-s}, 0, 4));
  // The largest spans, (2^63 - 2)·(2^63 - 1) ≈ 2^126 each: two summed would
  // wrap even 128 bits.
  CHECK_FALSE(view_byte_range({kMax, kMax, kMax, kMax}, {kMax, kMax, kMax, kMax}, 0, 1));
  CHECK_FALSE(view_byte_range({kMax, kMax, kMax}, {kMin, kMin, kMin}, kMax, 1));
  // At the edge: the highest byte is INT64_MAX - 1, the end INT64_MAX.
  CHECK(view_byte_range({2}, {kMax - 1}, 0, 1) == ByteRange{0, kMax});
  CHECK_FALSE(view_byte_range({2}, {kMax}, 0, 1));  // end 2^63
  CHECK(view_byte_range({2}, {kMin + 2}, kMax - 1, 1) == ByteRange{0, kMax});  // from the top down to byte 0
  CHECK_FALSE(view_byte_range({2}, {kMin}, kMax, 2));  // begin -1·2 fine, end 2^63·2 not
}

TEST_CASE("no view at all: negative sizes, mismatched ranks, no element size", "[model][checkpoint][view]") {
  CHECK_FALSE(view_byte_range({-1}, {1}, 0, 4));
  CHECK_FALSE(view_byte_range({-2, -3}, {3, 1}, 0, 4));  // numel 6, yet no such view
  CHECK_FALSE(view_byte_range({0, -1}, {1, 1}, 0, 4));
  CHECK_FALSE(view_byte_range({2, 3}, {3}, 0, 4));
  CHECK_FALSE(view_byte_range({2}, {1}, 0, 0));
  CHECK_FALSE(view_fits_storage({-2, -3}, {3, 1}, 0, 4, 1 << 20));
}
