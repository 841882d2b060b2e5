#include "vins/runner/png_gray_reader.h"

#include <fcntl.h>
#include <libdeflate.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "vins/runner/png_unfilter.h"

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
  const std::size_t raw_bytes = stride * rows;
  raw_.resize(raw_bytes + kUnfilterSlack);
  std::size_t inflated = 0;
  if (libdeflate_zlib_decompress(inflater_->d, idat_.data(), idat_.size(), raw_.data(),
                                 raw_bytes, &inflated) != LIBDEFLATE_SUCCESS ||
      inflated != raw_bytes) {
    return fail(why, "has corrupt image data");
  }
  filter_counts_.fill(0);
  for (std::size_t y = 0; y < rows; ++y) {
    if (raw_[stride * y] > 4) return fail(why, "has an unknown row filter");
    ++filter_counts_[raw_[stride * y]];
  }
  cv::Mat image(static_cast<int>(rows), static_cast<int>(cols), CV_8UC1);
  unfilterPng(raw_.data(), static_cast<int>(cols), static_cast<int>(rows), image.data,
              image.step[0]);
  if (why != nullptr) why->clear();
  return image;
}

}  // namespace vins::runner
