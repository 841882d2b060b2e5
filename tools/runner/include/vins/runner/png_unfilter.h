#pragma once
// Undoing the five PNG row filters (PNG specification, section 9) of an 8-bit greyscale image,
// the step of PngGrayReader after the inflate.
#include <cstddef>
#include <cstdint>

namespace vins::runner {

/// Bytes that unfilterPng may read past the end of the filtered data (it loads 16-byte rows
/// of a block at once; the bytes read there are never used).
constexpr std::size_t kUnfilterSlack = 32;

/// @brief Undoes the row filters of @p rows rows of @p cols pixels.
/// @param raw per row a filter byte (0 None, 1 Sub, 2 Up, 3 Average, 4 Paeth; every one must be
///        at most 4) and the row's @p cols filtered bytes, the rows back to back; readable up to
///        kUnfilterSlack bytes past its end.
/// @param out the first pixel of the image, rows @p out_step bytes apart.
void unfilterPng(const std::uint8_t* raw, int cols, int rows, std::uint8_t* out,
                 std::size_t out_step);

/// @brief The same, one row (or two) at a time: the reference unfilterPng is tested against
/// and the path for rows that do not fill a block of 16.
void unfilterPngByRows(const std::uint8_t* raw, int cols, int rows, std::uint8_t* out,
                       std::size_t out_step);

}  // namespace vins::runner
