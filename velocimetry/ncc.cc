#include "velocimetry/ncc.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "core/error.h"

namespace rivermetry {

SubpixelMethod ParseSubpixelMethod(const std::string& name) {
  if (name == "parabola") return SubpixelMethod::kParabola;
  if (name == "gaussian") return SubpixelMethod::kGaussian;
  if (name == "centroid") return SubpixelMethod::kCentroid;
  ThrowInput("unknown sub-pixel method '{}' (expected parabola, gaussian or centroid)", name);
}

const char* ToString(SubpixelMethod m) {
  switch (m) {
    case SubpixelMethod::kParabola: return "parabola";
    case SubpixelMethod::kGaussian: return "gaussian";
    case SubpixelMethod::kCentroid: return "centroid";
  }
  return "?";
}

bool ExtractTemplate(const cv::Mat& gray, cv::Point2d center, int size_px, cv::Mat* templ) {
  const double h = (size_px - 1) / 2.0;
  if (center.x - h < 0 || center.y - h < 0 || center.x + h > gray.cols - 1 || center.y + h > gray.rows - 1)
    return false;
  cv::getRectSubPix(gray, cv::Size(size_px, size_px), cv::Point2f(float(center.x), float(center.y)), *templ, CV_8U);
  return true;
}

double TemplateStdDev(const cv::Mat& templ) {
  cv::Scalar mean, std;
  cv::meanStdDev(templ, mean, std);
  return std[0];
}

namespace {

double Parabola(double l, double c, double r) {
  const double d = l - 2 * c + r;
  if (!(std::abs(d) > 1e-12)) return 0.0;
  const double off = 0.5 * (l - r) / d;
  return std::abs(off) <= 1.0 ? off : 0.0;
}


// 2D quadratic through the 3x3 neighbourhood of the peak (with the cross term: the correlation peak of a
// real texture is tilted, and separable 1D fits are then biased). On log scores for the Gaussian variant.
template <typename F>
void Quadratic2d(const F& R, bool log_scores, double* ox, double* oy) {
  double v[3][3];
  bool positive = true;
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      v[dy + 1][dx + 1] = R(dx, dy);
      positive = positive && v[dy + 1][dx + 1] > 0;
    }
  if (log_scores && positive)
    for (auto& row : v)
      for (double& x : row) x = std::log(x);
  const double gx = 0.5 * (v[1][2] - v[1][0]);
  const double gy = 0.5 * (v[2][1] - v[0][1]);
  const double hxx = v[1][2] - 2 * v[1][1] + v[1][0];
  const double hyy = v[2][1] - 2 * v[1][1] + v[0][1];
  const double hxy = 0.25 * (v[2][2] - v[2][0] - v[0][2] + v[0][0]);
  const double det = hxx * hyy - hxy * hxy;
  if (hxx < 0 && det > 1e-12) {
    const double x = -(hyy * gx - hxy * gy) / det;
    const double y = -(hxx * gy - hxy * gx) / det;
    if (std::abs(x) <= 1 && std::abs(y) <= 1) {
      *ox = x;
      *oy = y;
      return;
    }
  }
  *ox = Parabola(v[1][0], v[1][1], v[1][2]);
  *oy = Parabola(v[0][1], v[1][1], v[2][1]);
}

// TM_CCOEFF_NORMED computed directly (faster than cv::matchTemplate's DFT path for the small windows of
// particle tracking): score = sum(T' W) / sqrt(sum(T'^2) * (sum(W^2) - sum(W)^2 / N)), T' = T - mean(T).
// `result` (n x n, row-major, n = window - template + 1 <= kMaxSurface) is the caller's buffer: no allocation
// per match. The cross sums run over the template in the same order (row a, then column b) for every
// position, vectorised across the positions j of a row, so each score is the same float as a scalar loop's;
// the window sums are integers (exact in any order).
constexpr int kMaxSurface = 41;
constexpr int kMaxTemplate = 41;

// cross[j] = sum over a, b of tz[a][b] * window[i + a][j + b] for the positions j < n of row i, accumulated in
// the order (a, b) for each j. L > 0: L >= n lanes (a multiple of 4) in registers, without a scalar tail (the
// extra positions read on into the next row, or into the zeroed end of the buffer, and are discarded); L = 0:
// n lanes. Measured per match (11 px template): +-2 px 1.35 -> 0.93 us, +-3 px 1.8 -> 1.2 us, +-7 px 6.0 ->
// 3.8 us against the compiler's own vectorisation of the n-lane loop.
template <int L>
inline void CrossRow(const float* wf, const float* tz, int w, int t, int i, int n, float* cross) {
  if constexpr (L > 0) {
    // L / 4 vectors of 4 floats (GCC vector extension: lane-wise multiply and add, no FMA at this target,
    // so each lane is the scalar loop's float sum).
    typedef float V4 __attribute__((vector_size(16)));
    constexpr int kV = L / 4;
    V4 acc[kV];
    for (int v = 0; v < kV; ++v) acc[v] = V4{0.f, 0.f, 0.f, 0.f};
    for (int a = 0; a < t; ++a) {
      const float* wr = &wf[(i + a) * w];
      const float* tr = &tz[a * t];
      for (int b = 0; b < t; ++b) {
        const V4 tb = V4{tr[b], tr[b], tr[b], tr[b]};
        const float* wrb = wr + b;
        for (int v = 0; v < kV; ++v) {
          V4 x;
          std::memcpy(&x, wrb + 4 * v, sizeof(x));
          acc[v] += tb * x;
        }
      }
    }
    float out[L];
    std::memcpy(out, acc, sizeof(out));
    for (int j = 0; j < n; ++j) cross[j] = out[j];
  } else {
    for (int j = 0; j < n; ++j) cross[j] = 0.f;
    for (int a = 0; a < t; ++a) {
      const float* wr = &wf[(i + a) * w];
      const float* tr = &tz[a * t];
      for (int b = 0; b < t; ++b) {
        const float tb = tr[b];
        const float* wrb = wr + b;
        for (int j = 0; j < n; ++j) cross[j] += tb * wrb[j];
      }
    }
  }
}

void NccSurface(const cv::Mat& window, const cv::Mat& templ, float* result) {
  const int t = templ.cols, w = window.cols, n = w - t + 1;
  const int N = t * t;
  float tz[kMaxTemplate * kMaxTemplate];
  double mean = 0;
  for (int a = 0; a < t; ++a)
    for (int b = 0; b < t; ++b) mean += templ.at<uint8_t>(a, b);
  mean /= N;
  double st2 = 0;
  for (int a = 0; a < t; ++a)
    for (int b = 0; b < t; ++b) {
      tz[a * t + b] = float(templ.at<uint8_t>(a, b) - mean);
      st2 += double(tz[a * t + b]) * tz[a * t + b];
    }
  // The window as floats and its integral sums (integers).
  constexpr int kMaxWindow = kMaxSurface + kMaxTemplate - 1;
  float wf[kMaxWindow * kMaxWindow + 24];  // + the lanes CrossRow reads past the last row (scores discarded)
  int64_t is[(kMaxWindow + 1) * (kMaxWindow + 1)], iq[(kMaxWindow + 1) * (kMaxWindow + 1)];
  const int W = w + 1;
  std::fill(wf + w * w, wf + w * w + 24, 0.f);  // read by CrossRow's discarded lanes
  for (int x = 0; x <= w; ++x) is[x] = iq[x] = 0;
  for (int y = 0; y < w; ++y) {
    const uint8_t* row = window.ptr<uint8_t>(y);
    int64_t rs = 0, rq = 0;
    is[(y + 1) * W] = iq[(y + 1) * W] = 0;
    for (int x = 0; x < w; ++x) {
      const int v = row[x];
      wf[y * w + x] = float(v);
      rs += v;
      rq += v * v;
      is[(y + 1) * W + x + 1] = is[y * W + x + 1] + rs;
      iq[(y + 1) * W + x + 1] = iq[y * W + x + 1] + rq;
    }
  }
  for (int i = 0; i < n; ++i) {
    float cross[kMaxSurface + 16];
    if (n <= 8) CrossRow<8>(wf, tz, w, t, i, n, cross);
    else if (n <= 16) CrossRow<16>(wf, tz, w, t, i, n, cross);
    else if (n <= 24) CrossRow<24>(wf, tz, w, t, i, n, cross);
    else CrossRow<0>(wf, tz, w, t, i, n, cross);
    for (int j = 0; j < n; ++j) {
      auto box = [&](const int64_t* I) {
        return double(I[(i + t) * W + j + t] - I[i * W + j + t] - I[(i + t) * W + j] + I[i * W + j]);
      };
      const double sw = box(is), sq = box(iq);
      const double var = sq - sw * sw / N;
      const double den = std::sqrt(std::max(0.0, var) * st2);
      result[i * n + j] = den > 1e-9 ? float(cross[j] / den) : 0.f;
    }
  }
}

}  // namespace

NccMatch MatchTemplateNcc(const cv::Mat& gray, const cv::Mat& templ, cv::Point2d predicted_center, int margin_px,
                          SubpixelMethod method) {
  NccMatch m;
  const int t = templ.cols;
  const int half = (t - 1) / 2;
  const int cx = int(std::lround(predicted_center.x)), cy = int(std::lround(predicted_center.y));
  const int x0 = cx - half - margin_px, y0 = cy - half - margin_px;
  const int w = t + 2 * margin_px;
  if (x0 < 0 || y0 < 0 || x0 + w > gray.cols || y0 + w > gray.rows) return m;
  const cv::Mat window = gray(cv::Rect(x0, y0, w, w));
  float buffer[kMaxSurface * kMaxSurface];
  cv::Mat result;
  double max_v;
  cv::Point max_loc;
  if (2 * margin_px + 1 <= kMaxSurface && t <= kMaxTemplate) {
    const int n = 2 * margin_px + 1;
    NccSurface(window, templ, buffer);
    result = cv::Mat(n, n, CV_32F, buffer);
    // First maximum in row-major order (cv::minMaxLoc's choice).
    int best = 0;
    for (int k = 1; k < n * n; ++k)
      if (buffer[k] > buffer[best]) best = k;
    max_v = buffer[best];
    max_loc = cv::Point(best % n, best / n);
  } else {
    cv::matchTemplate(window, templ, result, cv::TM_CCOEFF_NORMED);
    cv::minMaxLoc(result, nullptr, &max_v, nullptr, &max_loc);
  }
  m.score = max_v;
  const int n = result.cols;
  if (max_loc.x == 0 || max_loc.y == 0 || max_loc.x == n - 1 || max_loc.y == n - 1) {
    m.at_border = true;
    return m;
  }
  auto R = [&](int dx, int dy) { return double(result.at<float>(max_loc.y + dy, max_loc.x + dx)); };
  double ox = 0, oy = 0;
  switch (method) {
    case SubpixelMethod::kParabola:
      Quadratic2d(R, false, &ox, &oy);
      break;
    case SubpixelMethod::kGaussian:
      Quadratic2d(R, true, &ox, &oy);
      break;
    case SubpixelMethod::kCentroid: {
      double lo = 1e9;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) lo = std::min(lo, R(dx, dy));
      double sw = 0, sx = 0, sy = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const double v = R(dx, dy) - lo;
          sw += v;
          sx += v * dx;
          sy += v * dy;
        }
      if (sw > 0) {
        ox = sx / sw;
        oy = sy / sw;
      }
      break;
    }
  }
  m.center = cv::Point2d(x0 + max_loc.x + ox + half, y0 + max_loc.y + oy + half);
  m.ok = true;
  return m;
}

}  // namespace rivermetry
