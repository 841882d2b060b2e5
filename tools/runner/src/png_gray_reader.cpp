#include "vins/runner/png_gray_reader.h"

#include <libdeflate.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>

namespace vins::runner {

namespace {

constexpr std::uint8_t kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
/// Larger images are left to OpenCV (and a corrupt header cannot ask for gigabytes).
constexpr std::uint32_t kMaxSide = 1 << 14;

std::uint32_t be32(const std::uint8_t* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}

cv::Mat fail(std::string* why, const char* reason) {
  if (why != nullptr) *why = reason;
  return cv::Mat();
}

/// The PNG predictor of the Paeth filter (PNG specification, section 9.4).
/// Written without branches (selects the compiler turns into conditional moves): the choice
/// follows the image content, which a branch predictor cannot.
inline int paeth(int a, int b, int c) {
  const int pa = std::abs(b - c);
  const int pb = std::abs(a - c);
  const int pc = std::abs(a + b - 2 * c);
  const bool take_a = (pa <= pb) & (pa <= pc);
  const bool take_b = pb <= pc;
  const int b_or_c = take_b ? b : c;
  return take_a ? a : b_or_c;
}

/// Undoes one row's filter (one byte per pixel: a is the pixel to the left, b the one above).
bool unfilterRow(int filter, const std::uint8_t* in, const std::uint8_t* above, int n,
                 std::uint8_t* out) {
  switch (filter) {
    case 0:  // None
      std::memcpy(out, in, static_cast<std::size_t>(n));
      return true;
    case 1: {  // Sub
      std::uint8_t left = 0;
      for (int i = 0; i < n; ++i) left = out[i] = static_cast<std::uint8_t>(in[i] + left);
      return true;
    }
    case 2:  // Up
      for (int i = 0; i < n; ++i) out[i] = static_cast<std::uint8_t>(in[i] + above[i]);
      return true;
    case 3: {  // Average
      int left = 0;
      for (int i = 0; i < n; ++i) {
        left = out[i] = static_cast<std::uint8_t>(in[i] + ((left + above[i]) >> 1));
      }
      return true;
    }
    case 4: {  // Paeth
      int left = 0;
      int upper_left = 0;
      for (int i = 0; i < n; ++i) {
        const int up = above[i];
        left = out[i] = static_cast<std::uint8_t>(in[i] + paeth(left, up, upper_left));
        upper_left = up;
      }
      return true;
    }
    default:
      return false;
  }
}

}  // namespace

struct PngGrayReader::Decompressor {
  libdeflate_decompressor* d = libdeflate_alloc_decompressor();
  ~Decompressor() { libdeflate_free_decompressor(d); }
};

PngGrayReader::PngGrayReader() : inflater_(std::make_unique<Decompressor>()) {}
PngGrayReader::~PngGrayReader() = default;

cv::Mat PngGrayReader::read(const std::string& path, std::string* why) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail(why, "cannot be opened");
  in.seekg(0, std::ios::end);
  const std::streamoff size = in.tellg();
  if (size <= 0) return fail(why, "is empty");
  in.seekg(0, std::ios::beg);
  file_.resize(static_cast<std::size_t>(size));
  if (!in.read(reinterpret_cast<char*>(file_.data()), size)) return fail(why, "cannot be read");
  return decode(file_, why);
}

cv::Mat PngGrayReader::decode(const std::vector<std::uint8_t>& file, std::string* why) {
  if (inflater_->d == nullptr) return fail(why, "no decompressor (out of memory)");
  if (file.size() < sizeof(kSignature) || std::memcmp(file.data(), kSignature, 8) != 0) {
    return fail(why, "is not a PNG file");
  }
  // The chunks: IHDR first; IDATs concatenated; IEND last. Every CRC is checked.
  std::uint32_t cols = 0;
  std::uint32_t rows = 0;
  bool have_header = false;
  bool have_end = false;
  idat_.clear();
  std::size_t pos = 8;
  while (!have_end) {
    if (file.size() - pos < 12) return fail(why, "is truncated");
    const std::uint32_t length = be32(&file[pos]);
    if (length > file.size() - pos - 12) return fail(why, "is truncated");
    const std::uint8_t* type = &file[pos + 4];
    const std::uint8_t* data = &file[pos + 8];
    const std::uint32_t crc = be32(data + length);
    if (libdeflate_crc32(0, type, 4 + static_cast<std::size_t>(length)) != crc) {
      return fail(why, "has a chunk with a wrong CRC");
    }
    if (std::memcmp(type, "IHDR", 4) == 0) {
      if (have_header || length != 13) return fail(why, "has a bad IHDR chunk");
      cols = be32(data);
      rows = be32(data + 4);
      const int bit_depth = data[8], colour = data[9], compression = data[10], filter = data[11],
                interlace = data[12];
      if (bit_depth != 8 || colour != 0) return fail(why, "is not 8-bit greyscale");
      if (compression != 0 || filter != 0) return fail(why, "has an unknown compression");
      if (interlace != 0) return fail(why, "is interlaced");
      if (cols == 0 || rows == 0 || cols > kMaxSide || rows > kMaxSide) {
        return fail(why, "has an unsupported size");
      }
      have_header = true;
    } else if (!have_header) {
      return fail(why, "does not start with IHDR");
    } else if (std::memcmp(type, "IDAT", 4) == 0) {
      idat_.insert(idat_.end(), data, data + length);
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      have_end = true;
    } else if (std::memcmp(type, "tRNS", 4) == 0) {
      return fail(why, "has transparency");
    } else if ((type[0] & 0x20) == 0) {
      return fail(why, "has an unknown critical chunk");  // e.g. PLTE in a greyscale file
    }
    pos += 12 + static_cast<std::size_t>(length);
  }
  if (idat_.empty()) return fail(why, "has no image data");

  const std::size_t stride = static_cast<std::size_t>(cols) + 1;
  raw_.resize(stride * rows);
  std::size_t inflated = 0;
  if (libdeflate_zlib_decompress(inflater_->d, idat_.data(), idat_.size(), raw_.data(),
                                 raw_.size(), &inflated) != LIBDEFLATE_SUCCESS ||
      inflated != raw_.size()) {
    return fail(why, "has corrupt image data");
  }
  filter_counts_.fill(0);
  cv::Mat image(static_cast<int>(rows), static_cast<int>(cols), CV_8UC1);
  std::vector<std::uint8_t> zeros(cols, 0);
  const int n = static_cast<int>(cols);
  for (int y = 0; y < static_cast<int>(rows); ++y) {
    const std::uint8_t* row = raw_.data() + stride * static_cast<std::size_t>(y);
    const std::uint8_t* above = y == 0 ? zeros.data() : image.ptr<std::uint8_t>(y - 1);
    if (!unfilterRow(row[0], row + 1, above, n, image.ptr<std::uint8_t>(y))) {
      return fail(why, "has an unknown row filter");
    }
    ++filter_counts_[row[0]];
  }
  if (why != nullptr) why->clear();
  return image;
}

}  // namespace vins::runner
