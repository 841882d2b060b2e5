#include "vins/runner/png_gray_reader.h"

#include <fcntl.h>
#include <libdeflate.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <iterator>
#include <utility>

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

/// The PNG predictor of the Paeth filter (PNG specification, section 9.4): a when
/// |b - c| <= |a - c| and |b - c| <= |a + b - 2c|, else b when |a - c| <= |a + b - 2c|, else c.
/// The choice follows the image content, which a branch predictor cannot, so it is made with
/// masks (a compiler turns ternaries here into a branch in one of the two interleaved rows).
inline int paeth(int a, int b, int c) {
  const int pa = std::abs(b - c);
  const int pb = std::abs(a - c);
  const int pc = std::abs(a + b - 2 * c);
  const int not_a = -static_cast<int>((pa > pb) | (pa > pc));  // all ones: a is not taken
  const int use_c = -static_cast<int>(pb > pc);
  const int b_or_c = b ^ ((b ^ c) & use_c);
  return a ^ ((a ^ b_or_c) & not_a);
}

/// The predictor of row filter F (0 None, 1 Sub, 2 Up, 3 Average, 4 Paeth) from the pixel to
/// the left (a), the one above (b) and the one above-left (c).
template <int F>
inline int predict(int a, int b, int c) {
  if constexpr (F == 0) {
    return 0;
  } else if constexpr (F == 1) {
    return a;
  } else if constexpr (F == 2) {
    return b;
  } else if constexpr (F == 3) {
    return (a + b) >> 1;
  } else {
    return paeth(a, b, c);
  }
}

/// Undoes the filters of two consecutive rows in one pass (one byte per pixel; @p above is the
/// row before the first, zeros for the image's first row). Sub, Average and Paeth make each
/// pixel wait for the one to its left; with the second row in the same loop the processor
/// works on two such chains at once (the second only needs the first row's pixel above, which
/// is ready a step earlier), which nearly halves the time of the usual row-by-row loop.
template <int F0, int F1>
void unfilterRowPair(const std::uint8_t* __restrict in0, const std::uint8_t* __restrict in1,
                     const std::uint8_t* __restrict above, int n, std::uint8_t* __restrict out0,
                     std::uint8_t* __restrict out1) {
  int a0 = 0, c0 = 0, a1 = 0, c1 = 0;
  for (int i = 0; i < n; ++i) {
    const int b0 = above[i];
    a0 = static_cast<std::uint8_t>(in0[i] + predict<F0>(a0, b0, c0));
    out0[i] = static_cast<std::uint8_t>(a0);
    c0 = b0;
    a1 = static_cast<std::uint8_t>(in1[i] + predict<F1>(a1, a0, c1));
    out1[i] = static_cast<std::uint8_t>(a1);
    c1 = a0;
  }
}

/// The same for a single row (the last one of an image with an odd number of rows).
template <int F>
void unfilterRow(const std::uint8_t* __restrict in, const std::uint8_t* __restrict above, int n,
                 std::uint8_t* __restrict out) {
  int a = 0, c = 0;
  for (int i = 0; i < n; ++i) {
    const int b = above[i];
    a = static_cast<std::uint8_t>(in[i] + predict<F>(a, b, c));
    out[i] = static_cast<std::uint8_t>(a);
    c = b;
  }
}

using RowPairFn = void (*)(const std::uint8_t*, const std::uint8_t*, const std::uint8_t*, int,
                           std::uint8_t*, std::uint8_t*);
using RowFn = void (*)(const std::uint8_t*, const std::uint8_t*, int, std::uint8_t*);

template <int F0, int... F1>
constexpr std::array<RowPairFn, 5> pairsStartingWith(std::integer_sequence<int, F1...>) {
  return {&unfilterRowPair<F0, F1>...};
}

template <int... F0>
constexpr std::array<std::array<RowPairFn, 5>, 5> allPairs(std::integer_sequence<int, F0...> s) {
  return {pairsStartingWith<F0>(s)...};
}

constexpr std::array<std::array<RowPairFn, 5>, 5> kRowPairs =
    allPairs(std::make_integer_sequence<int, 5>{});
constexpr std::array<RowFn, 5> kRows = {&unfilterRow<0>, &unfilterRow<1>, &unfilterRow<2>,
                                        &unfilterRow<3>, &unfilterRow<4>};

}  // namespace

struct PngGrayReader::Decompressor {
  libdeflate_decompressor* d = libdeflate_alloc_decompressor();
  ~Decompressor() { libdeflate_free_decompressor(d); }
};

PngGrayReader::PngGrayReader() : inflater_(std::make_unique<Decompressor>()) {}
PngGrayReader::~PngGrayReader() = default;

cv::Mat PngGrayReader::read(const std::string& path, std::string* why) {
  // POSIX calls instead of a std::ifstream: its buffered read was a tenth of the time of a
  // whole decode (1.5 % of a run).
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return fail(why, "cannot be opened");
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    return fail(why, "cannot be opened");
  }
  if (st.st_size <= 0) {
    ::close(fd);
    return fail(why, "is empty");
  }
  file_.resize(static_cast<std::size_t>(st.st_size));
  std::size_t got = 0;
  while (got < file_.size()) {
    const ssize_t n = ::read(fd, file_.data() + got, file_.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  if (got != file_.size()) return fail(why, "cannot be read");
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
  const int h = static_cast<int>(rows);
  for (int y = 0; y < h; ++y) {
    if (raw_[stride * static_cast<std::size_t>(y)] > 4) return fail(why, "has an unknown row filter");
    ++filter_counts_[raw_[stride * static_cast<std::size_t>(y)]];
  }
  for (int y = 0; y < h; y += 2) {
    const std::uint8_t* row = raw_.data() + stride * static_cast<std::size_t>(y);
    const std::uint8_t* above = y == 0 ? zeros.data() : image.ptr<std::uint8_t>(y - 1);
    if (y + 1 < h) {
      const std::uint8_t* next = row + stride;
      kRowPairs[row[0]][next[0]](row + 1, next + 1, above, n, image.ptr<std::uint8_t>(y),
                                 image.ptr<std::uint8_t>(y + 1));
    } else {
      kRows[row[0]](row + 1, above, n, image.ptr<std::uint8_t>(y));
    }
  }
  if (why != nullptr) why->clear();
  return image;
}

}  // namespace vins::runner
