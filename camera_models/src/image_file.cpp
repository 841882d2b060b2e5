#include "vins/common/image_file.h"

#include <dlfcn.h>

#include <opencv2/imgcodecs.hpp>  // the flag and the declaration only: not linked
#include <type_traits>

namespace vins::common {

namespace {

using Imread = cv::Mat (*)(const std::string&, int);
static_assert(std::is_same_v<Imread, decltype(&cv::imread)>,
              "cv::imread's signature differs from the one looked up by name");

/// cv::imread's mangled name: cv::imread(std::string const&, int), for the string ABI in use.
#if defined(_GLIBCXX_USE_CXX11_ABI) && _GLIBCXX_USE_CXX11_ABI == 0
constexpr const char* kImreadSymbol = "_ZN2cv6imreadERKSsi";
#else
constexpr const char* kImreadSymbol =
    "_ZN2cv6imreadERKNSt7__cxx1112basic_stringIcSt11char_traitsIcESaIcEEEi";
#endif

struct Codecs {
  Imread imread = nullptr;
  std::string error;
};

const Codecs& codecs() {
  static const Codecs loaded = [] {
    Codecs c;
    // The library this build was linked against (its soname, from CMake); kept loaded.
    void* handle = dlopen(VINS_OPENCV_IMGCODECS_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      const char* why = dlerror();
      c.error = std::string("cannot load OpenCV's image codecs (") + VINS_OPENCV_IMGCODECS_SONAME +
                "): " + (why != nullptr ? why : "unknown error");
      return c;
    }
    c.imread = reinterpret_cast<Imread>(dlsym(handle, kImreadSymbol));
    if (c.imread == nullptr) {
      c.error = std::string(VINS_OPENCV_IMGCODECS_SONAME) + " has no cv::imread(string, int)";
    }
    return c;
  }();
  return loaded;
}

}  // namespace

cv::Mat readGrayImage(const std::string& path, std::string* error) {
  const Codecs& c = codecs();
  if (c.imread == nullptr) {
    if (error != nullptr) *error = c.error;
    return cv::Mat();
  }
  return c.imread(path, cv::IMREAD_GRAYSCALE);
}

}  // namespace vins::common
