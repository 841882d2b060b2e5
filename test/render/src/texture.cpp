#include "vins/render/texture.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace vins::render {

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr int kShift = 4;  // sub-texel bits of the polygon vertices
constexpr double kShiftScale = 1 << kShift;

cv::Point toFixed(double x, double y) {
  return {static_cast<int>(std::lround(x * kShiftScale)),
          static_cast<int>(std::lround(y * kShiftScale))};
}

/// Draws one random shape of size about @p size_px centred at (cx, cy).
void drawShape(cv::Mat* img, double cx, double cy, double size_px, double mean_grey,
               double spread_grey, SplitMix64* rng) {
  const double grey =
      std::floor(std::clamp(mean_grey + rng->uniform(-spread_grey, spread_grey), 4.0, 251.0));
  const cv::Scalar colour(grey);
  const double kind = rng->uniform();
  if (kind < 0.15) {  // disc
    const double r = size_px * rng->uniform(0.2, 0.5);
    cv::circle(*img, toFixed(cx, cy), static_cast<int>(std::lround(r * kShiftScale)), colour,
               cv::FILLED, cv::LINE_8, kShift);
    return;
  }
  cv::Point pts[6];
  int n = 0;
  if (kind < 0.55) {  // rectangle, rotated or axis-aligned
    const double a = 0.5 * size_px * rng->uniform(0.3, 1.2);
    const double b = 0.5 * size_px * rng->uniform(0.3, 1.2);
    const double ang = rng->uniform() < 0.3 ? 0.0 : rng->uniform(0.0, kPi);
    const double c = std::cos(ang), s = std::sin(ang);
    const double corners[4][2] = {{-a, -b}, {a, -b}, {a, b}, {-a, b}};
    for (const auto& k : corners) {
      pts[n++] = toFixed(cx + c * k[0] - s * k[1], cy + s * k[0] + c * k[1]);
    }
  } else {  // convex polygon with 3..6 vertices at sorted random angles
    n = 3 + static_cast<int>(rng->next() % 4);
    double angles[6];
    for (int i = 0; i < n; ++i) angles[i] = rng->uniform(0.0, 2.0 * kPi);
    std::sort(angles, angles + n);
    for (int i = 0; i < n; ++i) {
      const double r = size_px * rng->uniform(0.3, 0.7);
      pts[i] = toFixed(cx + r * std::cos(angles[i]), cy + r * std::sin(angles[i]));
    }
  }
  cv::fillConvexPoly(*img, pts, n, colour, cv::LINE_8, kShift);
}
}  // namespace

double SplitMix64::gaussian() {
  double u1 = uniform();
  while (u1 <= 1e-300) u1 = uniform();
  const double u2 = uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

MipTexture::MipTexture(const cv::Mat& level0, double texel_size_m)
    : texel_size_m_(texel_size_m), inv_texel_size_m_(1.0 / texel_size_m) {
  if (level0.empty() || level0.type() != CV_8UC1) {
    throw std::invalid_argument("MipTexture: level 0 must be a non-empty CV_8UC1 image");
  }
  if (!(texel_size_m > 0.0)) throw std::invalid_argument("MipTexture: texel size must be > 0");
  levels_.push_back(level0.clone());
  while (std::min(levels_.back().cols, levels_.back().rows) > 4) {
    const cv::Mat& prev = levels_.back();
    cv::Mat padded;
    cv::copyMakeBorder(prev, padded, 0, prev.rows % 2, 0, prev.cols % 2, cv::BORDER_REPLICATE);
    cv::Mat next;
    cv::resize(padded, next, cv::Size(padded.cols / 2, padded.rows / 2), 0, 0, cv::INTER_AREA);
    levels_.push_back(next);
  }
  for (size_t k = 0; k < levels_.size(); ++k) {
    inv_texel_size_by_level_.push_back(inv_texel_size_m_ / std::ldexp(1.0, static_cast<int>(k)));
  }
}

MipTexture MipTexture::procedural(double width_m, double height_m, uint64_t seed,
                                  const TextureParams& params) {
  if (!(width_m > 0.0) || !(height_m > 0.0) || !(params.texel_size_m > 0.0)) {
    throw std::invalid_argument("MipTexture::procedural: sizes must be > 0");
  }
  const double s = params.texel_size_m;
  const int w = static_cast<int>(std::ceil(width_m / s)) + 1;
  const int h = static_cast<int>(std::ceil(height_m / s)) + 1;
  SplitMix64 rng(seed);
  // Each surface has its own mean grey and contrast, so the hall's faces stand apart.
  const double mean_grey = rng.uniform(params.mean_grey_min, params.mean_grey_max);
  const double spread_grey = rng.uniform(params.spread_grey_min, params.spread_grey_max);
  cv::Mat img(h, w, CV_8UC1, cv::Scalar(std::floor(mean_grey)));
  const double area_px = static_cast<double>(w) * h;
  for (int k = 0; k < params.num_scales; ++k) {
    const double size_px = params.largest_shape_m / std::ldexp(1.0, k) / s;
    const double coverage =
        params.coverage.empty()
            ? 1.0
            : params.coverage[std::min(static_cast<size_t>(k), params.coverage.size() - 1)];
    const long count = std::lround(coverage * area_px / (size_px * size_px));
    for (long i = 0; i < count; ++i) {
      const double cx = rng.uniform(-0.5 * size_px, w + 0.5 * size_px);
      const double cy = rng.uniform(-0.5 * size_px, h + 0.5 * size_px);
      drawShape(&img, cx, cy, size_px, mean_grey, spread_grey, &rng);
    }
  }
  // Low-frequency shading: a ramp plus one long-wavelength cosine per axis (wavelengths of several
  // metres: far below the frequencies KLT works at).
  const double amp = params.gradient_amplitude;
  std::vector<double> gu(static_cast<size_t>(w)), gv(static_cast<size_t>(h));
  const double ramp_u = rng.uniform(-1.0, 1.0), ramp_v = rng.uniform(-1.0, 1.0);
  const double lam_u = rng.uniform(3.0, 7.0), lam_v = rng.uniform(3.0, 7.0);
  const double ph_u = rng.uniform(0.0, 2.0 * kPi), ph_v = rng.uniform(0.0, 2.0 * kPi);
  for (int x = 0; x < w; ++x) {
    const double u = x * s;
    gu[static_cast<size_t>(x)] =
        0.5 * amp * (ramp_u * (u / width_m - 0.5) + std::cos(2.0 * kPi * u / lam_u + ph_u));
  }
  for (int y = 0; y < h; ++y) {
    const double v = y * s;
    gv[static_cast<size_t>(y)] =
        0.5 * amp * (ramp_v * (v / height_m - 0.5) + std::cos(2.0 * kPi * v / lam_v + ph_v));
  }
  for (int y = 0; y < h; ++y) {
    uint8_t* row = img.ptr<uint8_t>(y);
    for (int x = 0; x < w; ++x) {
      const double g = row[x] + gu[static_cast<size_t>(x)] + gv[static_cast<size_t>(y)];
      row[x] = static_cast<uint8_t>(std::clamp(std::lround(g), 0L, 255L));
    }
  }
  return MipTexture(img, s);
}

float MipTexture::sampleLevel(double u_m, double v_m, int level) const {
  const cv::Mat& img = levels_[static_cast<size_t>(level)];
  const double inv = inv_texel_size_by_level_[static_cast<size_t>(level)];
  const double x = u_m * inv - 0.5;
  const double y = v_m * inv - 0.5;
  const double xf = std::floor(x), yf = std::floor(y);
  const float ax = static_cast<float>(x - xf), ay = static_cast<float>(y - yf);
  const int x0 = static_cast<int>(xf), y0 = static_cast<int>(yf);
  const int xa = std::clamp(x0, 0, img.cols - 1), xb = std::clamp(x0 + 1, 0, img.cols - 1);
  const int ya = std::clamp(y0, 0, img.rows - 1), yb = std::clamp(y0 + 1, 0, img.rows - 1);
  const uint8_t* ra = img.ptr<uint8_t>(ya);
  const uint8_t* rb = img.ptr<uint8_t>(yb);
  const float top = ra[xa] + ax * (static_cast<float>(ra[xb]) - ra[xa]);
  const float bot = rb[xa] + ax * (static_cast<float>(rb[xb]) - rb[xa]);
  return top + ay * (bot - top);
}

float MipTexture::sample(double u_m, double v_m, double footprint_m) const {
  const double texels = footprint_m * inv_texel_size_m_;
  if (!(texels > 1.0)) return sampleLevel(u_m, v_m, 0);
  const double lod = std::log2(texels);
  const int last = numLevels() - 1;
  const int l0 = static_cast<int>(lod);
  if (l0 >= last) return sampleLevel(u_m, v_m, last);
  const float a = static_cast<float>(lod - l0);
  const float s0 = sampleLevel(u_m, v_m, l0);
  const float s1 = sampleLevel(u_m, v_m, l0 + 1);
  return s0 + a * (s1 - s0);
}

}  // namespace vins::render
