#include "velocimetry/lspiv.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include <opencv2/core.hpp>
#include <opencv2/core/hal/hal.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "bathymetry/geotiff.h"
#include "core/constants.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/geodesy.h"
#include "core/log.h"
#include "core/stats.h"

namespace rivermetry {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Azimuth (deg clockwise from north) of an (east, north) vector.
double Azimuth(const Eigen::Vector2d& v) {
  double a = std::atan2(v.x(), v.y()) * kRadToDeg;
  return a < 0 ? a + 360 : a;
}
double AngleDiffDeg(double a, double b) {
  double d = std::fmod(std::abs(a - b), 360.0);
  return d > 180 ? 360 - d : d;
}

// One stored ortho frame: its water spans only (Orthorectifier::water_spans(), packed one after the other,
// row-major within each span; every water cell is in a span): a third of the grid's cells on the bank camera.
struct OrthoFrame {
  int64_t index = 0;
  double time_s = 0;
  std::unique_ptr<uint8_t[]> cells;  // Orthorectifier::water_span_cells() grey values
};

// The element of rank n / 2 of n grey values (what nth_element puts at v[n / 2]), by counting: the high nibble
// first, then the low nibble within its bin (no sort; ~3x faster than nth_element on 50 values).
uint8_t MedianOfBytes(const uint8_t* v, int n) {
  int hi[16] = {0}, lo[16] = {0};
  for (int i = 0; i < n; ++i) ++hi[v[i] >> 4];
  int k = n / 2, b = 0;
  while (k >= hi[b]) k -= hi[b++];
  for (int i = 0; i < n; ++i)
    if ((v[i] >> 4) == b) ++lo[v[i] & 15];
  int l = 0;
  while (k >= lo[l]) k -= lo[l++];
  return uint8_t(16 * b + l);
}

// Where each water span starts in an OrthoFrame's cells (one more entry: the total).
std::vector<int64_t> SpanOffsets(const std::vector<cv::Rect>& spans) {
  std::vector<int64_t> offset(spans.size() + 1, 0);
  for (size_t i = 0; i < spans.size(); ++i) offset[i + 1] = offset[i] + spans[i].area();
  return offset;
}

// An interrogation window: top-left cell of the IA and its water fraction.
struct Window {
  int x0 = 0, y0 = 0;
  double valid_fraction = 0;
  bool active = false;
};

// The frame as float with the background removed (and cells below `threshold` zeroed, when > 0), over the water
// spans; `out` (grid-sized CV_32F, reused from
// frame to frame) is 0 outside them. (Which cells are water is the `valid` mask's business: PlaceNormalized.)
void Enhanced(const OrthoFrame& frame, const std::vector<cv::Rect>& spans, const std::vector<int64_t>& offset,
              const cv::Mat& background, double threshold, cv::Mat* out) {
  cv::parallel_for_(cv::Range(0, int(spans.size())), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      const cv::Rect& r = spans[size_t(i)];
      const cv::Mat cells(r.height, r.width, CV_8U, frame.cells.get() + offset[size_t(i)]);
      cv::Mat f = (*out)(r);
      if (background.empty()) cells.convertTo(f, CV_32F);
      else cv::subtract(cells, background(r), f, cv::noArray(), CV_32F);  // exact: integers
      if (threshold > 0) cv::threshold(f, f, threshold, 0, cv::THRESH_TOZERO);
      RM_CHECK(f.data == out->ptr(r.y, r.x));  // written in place
    }
  });
}

// Copies the rectangle `r` of `img` (may reach outside) into `out` at (ox, oy), mean removed and scaled to unit
// energy over the water cells; other cells 0. Returns the energy before scaling (0: no texture).
double PlaceNormalized(const cv::Mat& img, const cv::Mat& valid, const cv::Rect& r, cv::Mat& out, int ox, int oy) {
  const cv::Rect inside = r & cv::Rect(0, 0, img.cols, img.rows);
  if (inside.area() < 4) return 0;
  const int w = inside.width, h = inside.height;
  const int dx = ox + inside.x - r.x, dy = oy + inside.y - r.y;
  double sum = 0;
  int n = 0;
  for (int y = 0; y < h; ++y) {
    const float* p = img.ptr<float>(inside.y + y) + inside.x;
    const uint8_t* v = valid.ptr<uint8_t>(inside.y + y) + inside.x;
    for (int x = 0; x < w; ++x)
      if (v[x]) sum += p[x], ++n;
  }
  if (n < 4) return 0;
  const float mean = float(sum / n);
  double e = 0;
  for (int y = 0; y < h; ++y) {
    const float* p = img.ptr<float>(inside.y + y) + inside.x;
    const uint8_t* v = valid.ptr<uint8_t>(inside.y + y) + inside.x;
    float* o = out.ptr<float>(dy + y) + dx;
    float row_e = 0;
    for (int x = 0; x < w; ++x) {
      const float d = v[x] ? p[x] - mean : 0.0f;  // invalid cells stay 0
      o[x] = d;
      row_e += d * d;
    }
    e += row_e;
  }
  if (e <= 1e-9) return 0;
  const float s = float(1.0 / std::sqrt(e));
  for (int y = 0; y < h; ++y) {
    float* o = out.ptr<float>(dy + y) + dx;
    for (int x = 0; x < w; ++x) o[x] *= s;
  }
  return e;
}

struct Peak {
  Eigen::Vector2d d = Eigen::Vector2d::Zero();  // sub-pixel displacement (cells)
  double value = 0, ratio = 0;
  bool ok = false;
};

// Zero total displacement is excluded from the peak search within this many cells (Chebyshev) when the search
// area was shifted farther than kZeroExcludedCells + 2 cells: what still correlates there is static (a video
// codec's repeated blocks in slow, faint water, measured 10-35 % low without it), not the flow's texture.
constexpr int kZeroExcludedCells = 2;

// Peak of a circular correlation plane (N x N, displacement d at index d mod N) within |d| <= margin; `shift`:
// the search area's offset (zero total displacement lies at d = -shift).
Peak FindPeak(const cv::Mat& c, int margin, const Eigen::Vector2i& shift = Eigen::Vector2i::Zero()) {
  const int N = c.rows;
  auto at = [&](int dx, int dy) { return c.at<float>((dy + N) % N, (dx + N) % N); };
  const bool exclude_zero = shift.cwiseAbs().maxCoeff() > kZeroExcludedCells + 2;
  auto zero_dist = [&](int dx, int dy) { return std::max(std::abs(dx + shift.x()), std::abs(dy + shift.y())); };
  Peak p;
  int bx = 0, by = 0;
  float best = -1e30f;
  for (int dy = -margin; dy <= margin; ++dy)
    for (int dx = -margin; dx <= margin; ++dx)
      if (at(dx, dy) > best && !(exclude_zero && zero_dist(dx, dy) <= kZeroExcludedCells))
        best = at(dx, dy), bx = dx, by = dy;
  if (!(best > 0)) return p;
  // A maximum on the border of the excluded zone is the flank of the zero peak, not a peak.
  if (exclude_zero && zero_dist(bx, by) == kZeroExcludedCells + 1) return p;
  // Secondary peak: the highest local maximum at least 2 cells from the primary.
  float second = 0;
  for (int dy = -margin; dy <= margin; ++dy)
    for (int dx = -margin; dx <= margin; ++dx) {
      if (std::abs(dx - bx) <= 2 && std::abs(dy - by) <= 2) continue;
      if (exclude_zero && zero_dist(dx, dy) <= kZeroExcludedCells + 1) continue;
      const float v = at(dx, dy);
      if (v <= second) continue;
      bool local_max = true;
      for (int ey = -1; ey <= 1 && local_max; ++ey)
        for (int ex = -1; ex <= 1; ++ex)
          if ((ex || ey) && std::abs(dx + ex) <= margin && std::abs(dy + ey) <= margin && at(dx + ex, dy + ey) > v) {
            local_max = false;
            break;
          }
      if (local_max) second = v;
    }
  // Three-point Gaussian fit per axis (parabolic where a neighbour is not positive); a peak on the edge of the
  // search domain is not a peak.
  if (std::abs(bx) == margin || std::abs(by) == margin) return p;
  auto fit = [](double m, double c0, double pl) {
    if (m > 0 && c0 > 0 && pl > 0) {
      const double lm = std::log(m), l0 = std::log(c0), lp = std::log(pl);
      const double den = 2 * (lm - 2 * l0 + lp);
      return den < 0 ? (lm - lp) / den : 0.0;
    }
    const double den = 2 * (m - 2 * c0 + pl);
    return den < 0 ? (m - pl) / den : 0.0;
  };
  const double sx = fit(at(bx - 1, by), best, at(bx + 1, by));
  const double sy = fit(at(bx, by - 1), best, at(bx, by + 1));
  p.d = Eigen::Vector2d(bx + std::clamp(sx, -0.5, 0.5), by + std::clamp(sy, -0.5, 0.5));
  p.value = best;
  p.ratio = second > 0 ? std::min(99.0, double(best) / second) : 99.0;
  p.ok = true;
  return p;
}

// FFT correlation of interrogation windows, CCS-packed real spectra (N x N floats, N = the DFT size of the search
// area). OpenCV's DFT plans (cv::hal::DFT2D) are made once per thread and DFT size, not once per window, and the
// zero-padded input buffers stay zero outside the part a window writes (no setTo per window).
//   a: interrogation area (IA, W x W at the window) at (M, M); b: search area (SA, W + 2M, shifted) at (0, 0).
//   cross = FB * conj(FA): c(d) = sum A(x) B(x + d), the peak within |d| <= M.
class Correlator {
 public:
  Correlator(int window, int margin) : W_(window), M_(margin) { N_ = cv::getOptimalDFTSize(W_ + 2 * M_); }
  int dft_size() const { return N_; }
  int floats() const { return N_ * N_; }

  // The IA spectrum of window `w` of frame `a` into `out` (N x N floats); false when it has no texture.
  bool WindowSpectrum(const cv::Mat& a, const cv::Mat& valid, const Window& w, float* out) const {
    Buffers& t = Local();
    if (PlaceNormalized(a, valid, Rect(cv::Rect(w.x0, w.y0, W_, W_), a, t.pa, M_, M_), t.pa, M_, M_) <= 0) return false;
    t.forward_a->apply(t.pa.data, t.pa.step, reinterpret_cast<uchar*>(out), sizeof(float) * N_);
    return true;
  }
  // The SA spectrum of window `w` of frame `b`, shifted by `shift` cells; false when it has no texture.
  bool SearchSpectrum(const cv::Mat& b, const cv::Mat& valid, const Window& w, const Eigen::Vector2i& shift,
                      float* out) const {
    Buffers& t = Local();
    const int S = W_ + 2 * M_;
    const cv::Rect r(w.x0 - M_ + shift.x(), w.y0 - M_ + shift.y(), S, S);
    if (PlaceNormalized(b, valid, Rect(r, b, t.pb, 0, 0), t.pb, 0, 0) <= 0) return false;
    t.forward_b->apply(t.pb.data, t.pb.step, reinterpret_cast<uchar*>(out), sizeof(float) * N_);
    return true;
  }
  // FB * conj(FA) (CCS) into `cross`.
  void Cross(const float* fb, const float* fa, cv::Mat* cross) const {
    cv::mulSpectrums(cv::Mat(N_, N_, CV_32F, const_cast<float*>(fb)), cv::Mat(N_, N_, CV_32F, const_cast<float*>(fa)),
                     *cross, 0, true);
  }
  // The correlation plane of a cross-spectrum summed over `count` pairs: b was normalised over the whole SA, so
  // the plane is scaled by S / W (the IA-sized part of a uniform-energy SA carries W^2 / S^2 of its energy) and
  // divided by the count: a perfect match gives 1.
  void Plane(const cv::Mat& cross, int count, cv::Mat* plane) const {
    Buffers& t = Local();
    plane->create(N_, N_, CV_32F);
    t.inverse->apply(cross.data, cross.step, plane->data, plane->step);
    *plane *= double(W_ + 2 * M_) / W_ / std::max(1, count);
  }

 private:
  struct Buffers {
    int n = 0, w = 0, m = 0;
    cv::Mat pa, pb;  // zero-padded inputs
    cv::Ptr<cv::hal::DFT2D> forward_a, forward_b, inverse;
  };
  // This thread's buffers and plans for this DFT size.
  Buffers& Local() const {
    thread_local Buffers t;
    if (t.n != N_ || t.w != W_ || t.m != M_) {
      t.n = N_, t.w = W_, t.m = M_;
      t.pa = cv::Mat::zeros(N_, N_, CV_32F);
      t.pb = cv::Mat::zeros(N_, N_, CV_32F);
      t.forward_a = cv::hal::DFT2D::create(N_, N_, CV_32F, 1, 1, 0, W_ + M_);
      t.forward_b = cv::hal::DFT2D::create(N_, N_, CV_32F, 1, 1, 0, W_ + 2 * M_);
      t.inverse = cv::hal::DFT2D::create(N_, N_, CV_32F, 1, 1, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE, 0);
    }
    return t;
  }
  // `r` unchanged; when it reaches outside the image, the part of `buf` it is placed on is cleared first (a
  // clipped copy does not overwrite all of it). Outside that part `buf` is never written: it stays zero.
  static const cv::Rect& Rect(const cv::Rect& r, const cv::Mat& img, cv::Mat& buf, int ox, int oy) {
    if ((r & cv::Rect(0, 0, img.cols, img.rows)) != r) buf(cv::Rect(ox, oy, r.width, r.height)).setTo(0);
    return r;
  }
  int W_, M_, N_;
};

// The correlation of `pairs` (first frame of each pair; the second is `step` frames later) over the windows
// `ids`, frame by frame: each frame's spectra are computed once, when it is reached — the IA spectra of a first
// frame are kept until its second arrives, the SA spectra of a second frame are used at once — in parallel
// over the windows (cv::parallel_for_). `frame(k)` gives frame k's enhanced image (called once per frame, in
// increasing order); `on_pair(slot, cross)` gets the cross-spectrum of window ids[slot] for every pair where
// both sides have texture (windows in parallel; one window's pairs in order).
template <class FrameOf, class OnPair>
void CorrelatePairs(const Correlator& corr, const std::vector<Window>& windows, const std::vector<int>& ids,
                    const cv::Mat& valid, const std::vector<size_t>& pairs, int step,
                    const std::vector<Eigen::Vector2i>& shift, FrameOf frame, OnPair on_pair) {
  std::set<size_t> is_first, is_second, order;  // frames first of a pair, second of a pair, either
  for (size_t k : pairs) is_first.insert(k), is_second.insert(k + step), order.insert(k), order.insert(k + step);
  const size_t nf = size_t(corr.floats());
  struct Pending {
    std::unique_ptr<float[]> spectra;  // ids.size() x N x N
    std::vector<uint8_t> ok;
  };
  std::map<size_t, Pending> pending;  // IA spectra of first frames waiting for their second
  // Spectra buffers of pairs done, reused (a fresh 45 MB buffer per frame cost more in page faults and zeroing
  // than the DFTs written into it).
  std::vector<std::unique_ptr<float[]>> spare;
  for (size_t k : order) {
    const cv::Mat& img = frame(k);
    Pending* first = is_first.count(k) ? &pending[k] : nullptr;
    const Pending* partner = nullptr;
    if (is_second.count(k)) {
      const auto it = pending.find(k - step);
      RM_CHECK(it != pending.end());  // the first frame of a pair comes before its second
      partner = &it->second;
    }
    if (first) {
      if (!spare.empty()) {
        first->spectra = std::move(spare.back());
        spare.pop_back();
      } else {
        first->spectra.reset(new float[ids.size() * nf]);  // written before it is read (ok[s])
      }
      first->ok.assign(ids.size(), 0);
    }
    cv::parallel_for_(cv::Range(0, int(ids.size())), [&](const cv::Range& range) {
      std::vector<float> fb(nf);
      cv::Mat cross;
      for (int s = range.start; s < range.end; ++s) {
        const Window& w = windows[size_t(ids[s])];
        if (first) first->ok[s] = corr.WindowSpectrum(img, valid, w, first->spectra.get() + s * nf);
        if (partner && partner->ok[s] && corr.SearchSpectrum(img, valid, w, shift[size_t(ids[s])], fb.data())) {
          corr.Cross(fb.data(), partner->spectra.get() + s * nf, &cross);
          on_pair(s, cross);
        }
      }
    });
    if (partner) {
      const auto it = pending.find(k - step);
      spare.push_back(std::move(it->second.spectra));
      pending.erase(it);
    }
  }
}

// Normalised median test over the 3x3 neighbours (Westerweel & Scarano 2005). `d` per window (NaN = none).
std::vector<bool> MedianTest(const std::vector<Eigen::Vector2d>& d, int cols, int rows, double threshold, double eps) {
  std::vector<bool> bad(d.size(), false);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      const Eigen::Vector2d& v = d[size_t(r) * cols + c];
      if (!v.allFinite()) continue;
      std::vector<double> nx, ny;
      for (int dr = -1; dr <= 1; ++dr)
        for (int dc = -1; dc <= 1; ++dc) {
          if (!dr && !dc) continue;
          const int rr = r + dr, cc = c + dc;
          if (rr < 0 || cc < 0 || rr >= rows || cc >= cols) continue;
          const Eigen::Vector2d& u = d[size_t(rr) * cols + cc];
          if (u.allFinite()) nx.push_back(u.x()), ny.push_back(u.y());
        }
      if (nx.size() < 3) continue;
      for (int k = 0; k < 2; ++k) {
        std::vector<double>& n = k == 0 ? nx : ny;
        const double med = Quantile(n, 0.5);
        std::vector<double> res;
        for (double x : n) res.push_back(std::abs(x - med));
        const double rm = Quantile(res, 0.5);
        if (std::abs(v[k] - med) / (rm + eps) > threshold) bad[size_t(r) * cols + c] = true;
      }
    }
  return bad;
}

// Replaces non-finite entries by the median of their finite neighbours (growing rings), else `fallback`.
void FillPredictor(std::vector<Eigen::Vector2d>* d, int cols, int rows, const Eigen::Vector2d& fallback) {
  std::vector<Eigen::Vector2d> out = *d;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      if ((*d)[size_t(r) * cols + c].allFinite()) continue;
      Eigen::Vector2d fill = fallback;
      for (int ring = 1; ring <= 4; ++ring) {
        std::vector<double> xs, ys;
        for (int dr = -ring; dr <= ring; ++dr)
          for (int dc = -ring; dc <= ring; ++dc) {
            const int rr = r + dr, cc = c + dc;
            if (rr < 0 || cc < 0 || rr >= rows || cc >= cols) continue;
            const Eigen::Vector2d& u = (*d)[size_t(rr) * cols + cc];
            if (u.allFinite()) xs.push_back(u.x()), ys.push_back(u.y());
          }
        if (xs.size() >= 3) {
          fill = Eigen::Vector2d(Quantile(xs, 0.5), Quantile(ys, 0.5));
          break;
        }
      }
      out[size_t(r) * cols + c] = fill;
    }
  *d = out;
}

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

}  // namespace

void LspivOptions::Check() const {
  frames.Check();
  ortho.Check();
  RM_CHECK_OPTION(window_px >= 8 && window_px <= 512, "window_px", window_px);
  RM_CHECK_OPTION(overlap >= 0 && overlap <= 0.9, "overlap", overlap);
  RM_CHECK_OPTION(search_margin_px >= 1 && search_margin_px <= 4 * window_px, "search_margin_px", search_margin_px);
  RM_CHECK_OPTION(refine_margin_px >= 1 && refine_margin_px <= window_px, "refine_margin_px", refine_margin_px);
  RM_CHECK_OPTION(frame_step >= 0, "frame_step", frame_step);
  RM_CHECK_OPTION(target_displacement_px > 0, "target_displacement_px", target_displacement_px);
  RM_CHECK_OPTION(max_frame_step >= 1, "max_frame_step", max_frame_step);
  RM_CHECK_OPTION(predictor_pairs >= 2, "predictor_pairs", predictor_pairs);
  RM_CHECK_OPTION(pair_stride >= 0, "pair_stride", pair_stride);
  if (mode != "ensemble" && mode != "pairs") ThrowInput("option mode: '{}' (expected ensemble or pairs)", mode);
  RM_CHECK_OPTION(min_valid_fraction > 0 && min_valid_fraction <= 1, "min_valid_fraction", min_valid_fraction);
  if (background != "auto" && background != "on" && background != "off")
    ThrowInput("option background: '{}' (expected auto, on or off)", background);
  RM_CHECK_OPTION(background_frames >= 3, "background_frames", background_frames);
  RM_CHECK_OPTION(intensity_threshold >= 0 && intensity_threshold < 255, "intensity_threshold", intensity_threshold);
  RM_CHECK_OPTION(min_peak_ratio >= 1, "min_peak_ratio", min_peak_ratio);
  RM_CHECK_OPTION(min_correlation >= 0 && min_correlation < 1, "min_correlation", min_correlation);
  RM_CHECK_OPTION(median_test_threshold > 0, "median_test_threshold", median_test_threshold);
  RM_CHECK_OPTION(median_test_epsilon_px >= 0, "median_test_epsilon_px", median_test_epsilon_px);
  RM_CHECK_OPTION(min_speed_m_s >= 0 && max_speed_m_s > min_speed_m_s, "min_speed_m_s", min_speed_m_s);
  RM_CHECK_OPTION(main_direction_deg < 360, "main_direction_deg", main_direction_deg);
  RM_CHECK_OPTION(max_direction_deviation_deg > 0 && max_direction_deviation_deg <= 180, "max_direction_deviation_deg",
                  max_direction_deviation_deg);
  coregistration.Check();
  RM_CHECK_OPTION(min_registered_fraction >= 0 && min_registered_fraction <= 1, "min_registered_fraction",
                  min_registered_fraction);
  RM_CHECK_OPTION(max_memory_mb > 0, "max_memory_mb", max_memory_mb);
}

Json LspivReport::ToJson() const {
  Json j;
  j["frames"] = {{"path", frames.path},
                 {"width", frames.width},
                 {"height", frames.height},
                 {"delivered", frames.frames_delivered},
                 {"used", frames_used},
                 {"unregistered", frames_unregistered},
                 {"dropped_memory_limit", frames_dropped_memory},
                 {"duplicates_dropped", frames.duplicates_dropped},
                 {"effective_frame_rate_hz", frames.effective_frame_rate_hz}};
  j["ortho"] = ortho.ToJson();
  j["coregistration"] = {{"frames", coregistration.frames},
                         {"registered", coregistration.registered},
                         {"failed", coregistration.failed},
                         {"stable_template_error_mean_px", coregistration.template_error_mean_px}};
  j["pairs"] = {{"frame_step", frame_step},
                {"frame_step_max", frame_step_max},
                {"windows_longer_step", windows_longer_step},
                {"total", pairs_total},
                {"used", pairs_used},
                {"irregular_interval", pairs_irregular_interval},
                {"interval_s", pair_interval_s}};
  j["background_removed"] = background_removed;
  j["texture"] = {{"contrast_grey", texture_contrast}, {"cells_saturated", cells_saturated}};
  j["windows"] = windows;
  j["water_windows"] = windows_water;
  j["vectors_kept"] = vectors_kept;
  j["rejected_by"] = rejected_by;
  j["predictor_median_px_per_frame"] = predictor_median_px;
  j["displacement_median_px"] = displacement_median_px;
  j["main_direction_deg"] = main_direction_deg;
  j["speed_m_s"] = {{"median", speed_median_m_s}, {"p10", speed_p10_m_s}, {"p90", speed_p90_m_s}};
  j["seconds"] = {{"total", seconds_total},
                  {"frames_and_ortho", seconds_frames},
                  {"ortho", seconds_ortho},
                  {"background", seconds_background},
                  {"correlation", seconds_correlation},
                  {"predictor", seconds_predictor}};
  j["frames_per_second"] = frames_per_second;
  j["ortho_frames_memory_mb"] = peak_memory_frames_mb;
  j["warnings"] = warnings;
  return j;
}

Eigen::Vector2d CorrelateWindows(const cv::Mat& a, const cv::Mat& b, double* peak_ratio, double* correlation) {
  if (a.type() != CV_32F || b.type() != CV_32F || a.rows != a.cols || b.rows != b.cols || b.rows < a.rows + 2 ||
      (b.rows - a.rows) % 2 != 0)
    ThrowInput("CorrelateWindows: a square CV_32F window and a square CV_32F search area larger by an even margin "
               "expected (got {}x{} and {}x{})",
               a.cols, a.rows, b.cols, b.rows);
  const int W = a.rows, M = (b.rows - a.rows) / 2;
  // The window and the search area laid into one frame: the window at (M, M), the search area at (0, 0).
  cv::Mat img = cv::Mat::zeros(b.rows, 2 * b.cols, CV_32F);
  a.copyTo(img(cv::Rect(M, M, W, W)));
  b.copyTo(img(cv::Rect(b.cols, 0, b.cols, b.rows)));
  const cv::Mat valid(img.size(), CV_8U, cv::Scalar(255));
  Window w;
  w.x0 = M;
  w.y0 = M;
  const Correlator corr(W, M);
  const cv::Mat left = img(cv::Rect(0, 0, b.cols, b.rows)).clone(), right = img(cv::Rect(b.cols, 0, b.cols, b.rows)).clone();
  const cv::Mat v = valid(cv::Rect(0, 0, b.cols, b.rows));
  std::vector<float> fa(size_t(corr.floats())), fb(size_t(corr.floats()));
  if (!corr.WindowSpectrum(left, v, w, fa.data()) ||
      !corr.SearchSpectrum(right, v, w, Eigen::Vector2i::Zero(), fb.data()))
    ThrowProcessing("CorrelateWindows: a window has no texture");
  cv::Mat cross, plane;
  corr.Cross(fb.data(), fa.data(), &cross);
  corr.Plane(cross, 1, &plane);
  const Peak p = FindPeak(plane, M);
  if (peak_ratio) *peak_ratio = p.ratio;
  if (correlation) *correlation = p.value;
  if (!p.ok) return Eigen::Vector2d(kNaN, kNaN);
  return p.d;
}

LspivResult RunLspiv(const PtvInputs& inputs, const LspivOptions& options) {
  const auto t_start = std::chrono::steady_clock::now();
  options.Check();
  inputs.camera.Check();
  LspivResult result;
  LspivReport& rep = result.report;
  if (inputs.search_mask.empty()) ThrowInput("lspiv: no search mask");
  const double level = inputs.water_plane_in_world.d;
  if (std::abs(inputs.water_plane_in_world.normal.z() - 1) > 1e-9)
    ThrowInput("lspiv: the water plane must be horizontal (Z = level)");

  const auto t_ortho0 = std::chrono::steady_clock::now();
  const Orthorectifier ortho(inputs.camera, inputs.cam_from_world, level, inputs.search_mask, options.ortho);
  rep.seconds_ortho += Seconds(t_ortho0);
  rep.ortho = ortho.report();
  result.grid = ortho.grid();
  result.valid = ortho.valid().clone();
  const OrthoGrid& g = ortho.grid();
  const int W = options.window_px;
  if (W > g.cols || W > g.rows)
    ThrowInput("lspiv: window_px = {} is larger than the ortho grid ({} x {} cells of {:.4f} m): use a smaller window "
               "or a finer ortho.cell_size_m",
               W, g.cols, g.rows, g.cell_size_m);
  LogInfo("lspiv: ortho grid {} x {} cells of {:.4f} m ({} water cells; water pixels' footprint {:.4f} .. {:.4f} m)",
          g.cols, g.rows, g.cell_size_m, rep.ortho.cells_valid, rep.ortho.footprint_p10_m, rep.ortho.footprint_p90_m);

  // Co-registered frames and frames with their own pose land on the same ortho grid as a fixed camera's: the
  // static scene (bed through clear water, banks) stays in place there too, so "auto" removes it for every
  // camera (hovering UAV on the texture-only river: median error 78 % without, the static bed's zero peak).
  rep.background_removed = options.background != "off";

  // ---- frames -> ortho frames in memory
  FrameSource source(options.frames);
  if (source.width() != inputs.camera.width || source.height() != inputs.camera.height)
    ThrowInput("{}: frame size {}x{} differs from the camera's {}x{}", options.frames.path, source.width(),
               source.height(), inputs.camera.width, inputs.camera.height);
  // Each frame keeps its water spans only.
  const std::vector<cv::Rect>& spans = ortho.water_spans();
  const std::vector<int64_t> span_offset = SpanOffsets(spans);
  const int64_t frame_cells = span_offset.back();
  const double frame_mb = double(frame_cells) / (1024.0 * 1024.0);
  const int64_t max_frames_memory = std::max<int64_t>(2, int64_t(options.max_memory_mb / std::max(1e-9, frame_mb)));
  {
    const int64_t expected = source.report().container_frame_count;
    if (max_frames_memory < 2 * options.max_frame_step + 2)
      ThrowInput("lspiv: one ortho frame takes {:.1f} MB: max_memory_mb = {} holds only {} frames; raise max_memory_mb, "
                 "coarsen ortho.cell_size_m or set ortho.bounds",
                 frame_mb, options.max_memory_mb, max_frames_memory);
    if (expected > max_frames_memory && options.frames.max_frames < 0)
      LogWarning("lspiv: the clip has about {} frames; {} fit in max_memory_mb = {} ({:.1f} MB each): the rest is left "
                 "out (set frames.max_frames or max_memory_mb)",
                 expected, max_frames_memory, options.max_memory_mb, frame_mb);
  }
  std::unique_ptr<Coregistration> coreg;
  std::vector<OrthoFrame> frames;
  Frame frame;
  Progress progress("lspiv: frames", options.frames.max_frames > 0 ? options.frames.max_frames
                                                                  : source.report().container_frame_count,
                    "frames");
  const auto t_frames = std::chrono::steady_clock::now();
  int64_t delivered = 0;
  // Decoding runs in its own thread, at most kAhead frames ahead of the orthorectification (this thread).
  constexpr size_t kAhead = 4;
  std::mutex queue_mutex;
  std::condition_variable queue_cv;
  std::deque<Frame> queue;
  bool decoded_all = false, stop_decoding = false;
  std::exception_ptr decode_error;
  std::thread decoder([&] {
    try {
      Frame f;
      while (source.Next(&f)) {
        std::unique_lock<std::mutex> lock(queue_mutex);
        queue_cv.wait(lock, [&] { return queue.size() < kAhead || stop_decoding; });
        if (stop_decoding) break;
        queue.push_back(std::move(f));
        f = Frame();
        queue_cv.notify_all();
      }
    } catch (...) {
      decode_error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(queue_mutex);
    decoded_all = true;
    queue_cv.notify_all();
  });
  auto next_frame = [&](Frame* f) {
    std::unique_lock<std::mutex> lock(queue_mutex);
    queue_cv.wait(lock, [&] { return !queue.empty() || decoded_all; });
    if (queue.empty()) return false;
    *f = std::move(queue.front());
    queue.pop_front();
    queue_cv.notify_all();
    return true;
  };
  auto join_decoder = [&] {
    {
      std::lock_guard<std::mutex> lock(queue_mutex);
      stop_decoding = true;
      queue_cv.notify_all();
    }
    if (decoder.joinable()) decoder.join();
  };
  try {
    while (next_frame(&frame)) {
      ++delivered;
      progress.Update(delivered);
      if (int64_t(frames.size()) >= max_frames_memory) {
        ++rep.frames_dropped_memory;
        continue;
      }
      OrthoFrame of;
      of.index = frame.index;
      of.time_s = frame.time_s;
      const auto t0 = std::chrono::steady_clock::now();
      cv::Mat whole;  // a whole ortho frame where the water spans are not remapped alone
      if (!inputs.cam_from_world_per_frame.empty()) {
        const auto it = inputs.cam_from_world_per_frame.find(frame.index);
        if (it == inputs.cam_from_world_per_frame.end()) {
          ++rep.frames_unregistered;
          continue;
        }
        ortho.RectifyWithPose(frame.gray, it->second, &whole);
      } else if (options.coregister) {
        if (!coreg) coreg = std::make_unique<Coregistration>(options.coregistration, inputs.camera, frame.gray,
                                                             inputs.search_mask);
        const CoregistrationFrame cf = coreg->Register(frame.index, frame.gray);
        if (!cf.ok) {
          ++rep.frames_unregistered;
          continue;
        }
        ortho.RectifyRegistered(frame.gray, cf.ref_from_frame, &whole);
      } else if (frames.empty()) {
        ortho.Rectify(frame.gray, &whole);  // the whole grid: the first ortho frame is a picture too
      }
      of.cells.reset(new uint8_t[size_t(frame_cells)]);  // every value written below
      if (whole.empty()) {
        ortho.RectifyWaterPacked(frame.gray, of.cells.get());  // the water only: what the correlation reads
      } else {
        ortho.PackWater(whole, of.cells.get());
        if (frames.empty()) result.first_ortho = whole;
      }
      rep.seconds_ortho += Seconds(t0);
      frames.push_back(std::move(of));
    }
  } catch (...) {
    join_decoder();
    throw;
  }
  join_decoder();
  if (decode_error) std::rethrow_exception(decode_error);
  progress.Finish();
  rep.seconds_frames = Seconds(t_frames);
  rep.frames = source.report();
  result.first_frame = source.first_color();
  rep.frames_used = int64_t(frames.size());
  rep.peak_memory_frames_mb = int64_t(frame_mb * frames.size() + 0.5);
  if (rep.frames_dropped_memory > 0)
    rep.warnings.push_back(fmt::format("{} frames after the first {} were left out: max_memory_mb = {}",
                                       rep.frames_dropped_memory, frames.size(), options.max_memory_mb));
  if (coreg) {
    rep.coregistration = coreg->Summary();
    const double frac = double(rep.coregistration.registered) / std::max(1, rep.coregistration.frames);
    if (frac < options.min_registered_fraction)
      ThrowProcessing("lspiv: co-registration failed on {} of {} frames (registered fraction {:.2f} < "
                      "min_registered_fraction = {})",
                      rep.coregistration.failed, rep.coregistration.frames, frac, options.min_registered_fraction);
  }
  if (frames.size() < 3)
    ThrowInput("{}: only {} usable frame(s); LSPIV needs at least 3", options.frames.path, frames.size());

  // ---- background and texture statistics (a sample of frames spread over the clip)
  const cv::Mat& valid = ortho.valid();
  const auto t_background = std::chrono::steady_clock::now();
  {
    const int n = std::min<int>(options.background_frames, int(frames.size()));
    std::vector<const uint8_t*> stack;
    for (int i = 0; i < n; ++i)
      stack.push_back(frames[size_t(i) * (frames.size() - 1) / std::max(1, n - 1)].cells.get());
    cv::Mat bg(g.rows, g.cols, CV_8U, cv::Scalar(0));
    std::vector<double> stds;
    int64_t saturated = 0;
    std::mutex m;
    // Over the water spans (every water cell is in one; the frames keep only them).
    cv::parallel_for_(cv::Range(0, int(spans.size())), [&](const cv::Range& rr) {
      std::vector<uint8_t> v(n);
      std::vector<double> local_std;
      int64_t local_sat = 0;
      for (int k = rr.start; k < rr.end; ++k) {
        const cv::Rect& span = spans[size_t(k)];
        for (int r = span.y; r < span.y + span.height; ++r)
          for (int c = span.x; c < span.x + span.width; ++c) {
            if (!valid.at<uint8_t>(r, c)) continue;
            const int64_t at = span_offset[size_t(k)] + int64_t(r - span.y) * span.width + (c - span.x);
            double s = 0, s2 = 0;
            int sat = 0;
            for (int i = 0; i < n; ++i) {
              v[i] = stack[i][at];
              s += v[i], s2 += double(v[i]) * v[i];
              sat += v[i] == 0 || v[i] == 255;
            }
            if (2 * sat > n) ++local_sat;
            if ((r + c) % 4 == 0) local_std.push_back(std::sqrt(std::max(0.0, s2 / n - (s / n) * (s / n))));
            bg.at<uint8_t>(r, c) = MedianOfBytes(v.data(), n);  // = nth_element's v[n / 2]
          }
      }
      std::lock_guard<std::mutex> lock(m);
      stds.insert(stds.end(), local_std.begin(), local_std.end());
      saturated += local_sat;
    });
    rep.texture_contrast = stds.empty() ? 0 : Quantile(stds, 0.5);
    rep.seconds_background = Seconds(t_background);
    rep.cells_saturated = saturated;
    if (rep.background_removed) result.background = bg;
  }
  if (rep.texture_contrast < 0.5)
    ThrowProcessing("lspiv: the water shows no texture that changes over time (median temporal std {:.2f} grey levels "
                    "over {} water cells, {} saturated): flat or saturated water, or a frozen image",
                    rep.texture_contrast, rep.ortho.cells_valid, rep.cells_saturated);
  if (rep.cells_saturated > rep.ortho.cells_valid / 4)
    rep.warnings.push_back(fmt::format("{} of {} water cells are saturated in most frames", rep.cells_saturated,
                                       rep.ortho.cells_valid));

  // ---- windows
  const int step_px = std::max(1, int(std::lround(W * (1 - options.overlap))));
  const int gc = (g.cols - W) / step_px + 1, gr = (g.rows - W) / step_px + 1;
  result.grid_cols = gc;
  result.grid_rows = gr;
  result.grid_step_px = step_px;
  std::vector<Window> windows(size_t(gc) * gr);
  for (int r = 0; r < gr; ++r)
    for (int c = 0; c < gc; ++c) {
      Window& w = windows[size_t(r) * gc + c];
      w.x0 = c * step_px + (g.cols - ((gc - 1) * step_px + W)) / 2;
      w.y0 = r * step_px + (g.rows - ((gr - 1) * step_px + W)) / 2;
      w.valid_fraction = cv::countNonZero(valid(cv::Rect(w.x0, w.y0, W, W))) / double(W * W);
      w.active = w.valid_fraction >= options.min_valid_fraction;
    }
  rep.windows = int(windows.size());
  const int active = int(std::count_if(windows.begin(), windows.end(), [](const Window& w) { return w.active; }));
  rep.windows_water = active;
  if (active == 0)
    ThrowInput("lspiv: no {}-cell window is at least {:.0f} % water in the {} x {} ortho (cell {:.4f} m): use a smaller "
               "window_px or a finer ortho.cell_size_m",
               W, 100 * options.min_valid_fraction, g.cols, g.rows, g.cell_size_m);

  // Pair intervals.
  auto interval = [&](size_t k, int step) { return frames[k + step].time_s - frames[k].time_s; };
  const auto t_corr = std::chrono::steady_clock::now();
  // A frame with the background removed (once per frame and pass: CorrelatePairs asks for each frame once).
  cv::Mat enhanced = cv::Mat::zeros(g.rows, g.cols, CV_32F);  // one buffer for every frame: 0 outside the spans
  auto enhanced_frame = [&](size_t k) -> const cv::Mat& {
    Enhanced(frames[k], spans, span_offset, result.background, options.intensity_threshold, &enhanced);
    return enhanced;
  };
  // Runs one ensemble pass over `pairs` (first frame index of each pair) with a per-window shift; returns the
  // peaks (displacement per pair, cells) and the number of contributing pairs per window.
  auto used_windows = [&](const std::vector<bool>& use) {
    std::vector<int> ids;
    for (size_t i = 0; i < windows.size(); ++i)
      if (windows[i].active && use[i]) ids.push_back(int(i));
    return ids;
  };
  auto ensemble_pass = [&](const std::vector<size_t>& pairs, int step, int margin,
                           const std::vector<Eigen::Vector2i>& shift, const std::vector<bool>& use,
                           std::vector<int>* contributing) {
    const Correlator corr(W, margin);
    const int N = corr.dft_size();
    const std::vector<int> ids = used_windows(use);
    std::vector<cv::Mat> accum(ids.size());
    contributing->assign(windows.size(), 0);
    CorrelatePairs(corr, windows, ids, valid, pairs, step, shift, enhanced_frame, [&](int s, const cv::Mat& cross) {
      if (accum[s].empty()) accum[s] = cv::Mat::zeros(N, N, CV_32F);
      accum[s] += cross;
      ++(*contributing)[size_t(ids[s])];
    });
    std::vector<Peak> peaks(windows.size());
    cv::parallel_for_(cv::Range(0, int(ids.size())), [&](const cv::Range& range) {
      cv::Mat plane;
      for (int s = range.start; s < range.end; ++s) {
        if (accum[s].empty()) continue;
        const size_t i = size_t(ids[s]);
        corr.Plane(accum[s], (*contributing)[i], &plane);
        peaks[i] = FindPeak(plane, margin, shift[i]);
      }
    });
    return peaks;
  };

  // ---- pass 1: predictor at step 1 on a subset of the pairs
  std::vector<double> intervals1;
  for (size_t k = 0; k + 1 < frames.size(); ++k) intervals1.push_back(interval(k, 1));
  const double dt1 = Quantile(intervals1, 0.5);
  std::vector<size_t> pairs1;
  {
    const size_t n = frames.size() - 1;
    const size_t want = std::min<size_t>(n, size_t(options.predictor_pairs));
    for (size_t i = 0; i < want; ++i) {
      const size_t k = i * (n - 1) / std::max<size_t>(1, want - 1);
      if (std::abs(interval(k, 1) - dt1) <= 0.02 * dt1 && (pairs1.empty() || pairs1.back() != k)) pairs1.push_back(k);
    }
  }
  if (pairs1.size() < 2) ThrowProcessing("lspiv: fewer than 2 frame pairs with a regular interval");
  std::vector<int> contributing;
  const std::vector<Eigen::Vector2i> no_shift(windows.size(), Eigen::Vector2i::Zero());
  // On a large grid the predictor is measured on every other window in each direction (a quarter of the
  // work); the others get the median of their measured neighbours.
  std::vector<bool> use1(windows.size(), true);
  if (active > 400)
    for (size_t i = 0; i < windows.size(); ++i) use1[i] = (i % gc) % 2 == 0 && (i / gc) % 2 == 0;
  const std::vector<Peak> p1 = ensemble_pass(pairs1, 1, options.search_margin_px, no_shift, use1, &contributing);
  std::vector<Eigen::Vector2d> pred(windows.size(), Eigen::Vector2d(kNaN, kNaN));
  for (size_t i = 0; i < windows.size(); ++i)
    if (p1[i].ok && p1[i].ratio >= options.min_peak_ratio) pred[i] = p1[i].d;
  {
    const std::vector<bool> bad =
        MedianTest(pred, gc, gr, options.median_test_threshold, options.median_test_epsilon_px);
    std::vector<double> mags, xs, ys;
    for (size_t i = 0; i < pred.size(); ++i) {
      if (bad[i]) pred[i] = Eigen::Vector2d(kNaN, kNaN);
      if (pred[i].allFinite()) mags.push_back(pred[i].norm()), xs.push_back(pred[i].x()), ys.push_back(pred[i].y());
    }
    if (mags.size() < 3)
      ThrowProcessing("lspiv: the texture gives no correlation peak in {} of {} water windows (pass 1, {} pairs): "
                      "frames without moving texture, or displacements beyond search_margin_px = {} cells per frame",
                      active - int(mags.size()), active, pairs1.size(), options.search_margin_px);
    rep.predictor_median_px = Quantile(mags, 0.5);
    FillPredictor(&pred, gc, gr, Eigen::Vector2d(Quantile(xs, 0.5), Quantile(ys, 0.5)));
  }
  const double max_pred = [&] {
    std::vector<double> m;
    for (const auto& p : pred) m.push_back(p.norm());
    return Quantile(m, 0.95);
  }();
  int step = options.frame_step;
  if (step == 0)
    step = std::clamp(int(std::lround(options.target_displacement_px / std::max(1e-3, rep.predictor_median_px))), 1,
                      options.max_frame_step);
  step = std::min<int>(step, int(frames.size()) - 1);
  if (max_pred * step > 0.5 * W)
    rep.warnings.push_back(fmt::format("frame_step {} moves the texture by up to {:.1f} cells, more than half the {}-cell "
                                       "window: lower frame_step or raise window_px",
                                       step, max_pred * step, W));
  rep.frame_step = step;

  rep.seconds_predictor = Seconds(t_corr);

  // ---- pass 2: the pairs at `step` (one every pair_stride frames, 0: every `step`), the search area shifted by
  // the prediction. Pairs whose interval differs from the median interval at that step by more than 2 % (a dropped
  // or duplicated frame) are left out; `irregular` counts them.
  auto pairs_at = [&](int s, double* dt_s, int64_t* total, int64_t* irregular) {
    std::vector<double> iv;
    for (size_t k = 0; k + s < frames.size(); ++k) iv.push_back(interval(k, s));
    *dt_s = Quantile(iv, 0.5);
    std::vector<size_t> out;
    const size_t stride = size_t(options.pair_stride > 0 ? options.pair_stride : s);
    for (size_t k = 0; k + s < frames.size(); k += stride) {
      ++*total;
      if (std::abs(interval(k, s) - *dt_s) <= 0.02 * *dt_s) out.push_back(k);
      else ++*irregular;
    }
    return out;
  };
  double dt = 0;
  const std::vector<size_t> pairs = pairs_at(step, &dt, &rep.pairs_total, &rep.pairs_irregular_interval);
  rep.pair_interval_s = dt;
  rep.pairs_used = int64_t(pairs.size());
  // Per-window step (ensemble, per_window_step): a window whose predicted displacement at `step` falls short of
  // the target gets a longer step (up to max_frame_step), so that slow water moves by about the target too.
  std::vector<int> wstep(windows.size(), step);
  if (options.mode == "ensemble" && options.per_window_step && options.frame_step == 0)
    for (size_t i = 0; i < windows.size(); ++i) {
      const double d = pred[i].norm();
      const int want = d > 1e-6 ? int(std::lround(options.target_displacement_px / d)) : options.max_frame_step;
      wstep[i] = std::clamp(want, step, std::max(step, std::min<int>(options.max_frame_step, int(frames.size()) / 2)));
    }
  std::vector<double> wdt(windows.size(), dt);
  std::vector<Eigen::Vector2i> shift(windows.size());
  for (size_t i = 0; i < windows.size(); ++i)
    shift[i] = Eigen::Vector2i(int(std::lround(pred[i].x() * wstep[i])), int(std::lround(pred[i].y() * wstep[i])));
  const int margin2 = options.refine_margin_px;
  std::vector<Eigen::Vector2d> disp(windows.size(), Eigen::Vector2d(kNaN, kNaN));
  std::vector<double> ratio(windows.size(), 0), corr_value(windows.size(), 0);
  std::vector<int> npairs(windows.size(), 0);
  if (options.mode == "ensemble") {
    // One ensemble pass per distinct step, over the windows of that step.
    std::vector<int> steps(wstep);
    std::sort(steps.begin(), steps.end());
    steps.erase(std::unique(steps.begin(), steps.end()), steps.end());
    for (const int s : steps) {
      std::vector<bool> use(windows.size());
      for (size_t i = 0; i < windows.size(); ++i) use[i] = wstep[i] == s;
      std::vector<size_t> pairs_s = pairs;
      double dt_s = dt;
      if (s != step) {
        int64_t total_s = 0, irregular_s = 0;  // the report counts the common step's pairs only
        pairs_s = pairs_at(s, &dt_s, &total_s, &irregular_s);
        if (pairs_s.size() < 2) continue;
      }
      // The predictor's error grows with the step: the search margin too (as its square root: a wider search
      // only admits more noise peaks of the weaker, longer-step correlation).
      const int margin_s = s == step ? margin2 : int(std::ceil(margin2 * std::sqrt(double(s) / step)));
      std::vector<int> np;
      const std::vector<Peak> p2 = ensemble_pass(pairs_s, s, margin_s, shift, use, &np);
      for (size_t i = 0; i < windows.size(); ++i)
        if (use[i]) {
          npairs[i] = np[i];
          wdt[i] = dt_s;
          if (p2[i].ok) {
            disp[i] = p2[i].d + shift[i].cast<double>();
            ratio[i] = p2[i].ratio;
            corr_value[i] = p2[i].value;
          }
        }
      if (s != step)
        for (size_t i = 0; i < windows.size(); ++i) rep.windows_longer_step += use[i] && windows[i].active;
      rep.frame_step_max = std::max(rep.frame_step_max, s);
    }
  } else {
    // Per-pair vectors, each checked by its peak ratio, then the median per window.
    std::vector<std::vector<Eigen::Vector3d>> per(windows.size());  // dx, dy, ratio
    std::vector<std::vector<double>> cvals(windows.size());
    const Correlator corr(W, margin2);
    const std::vector<int> ids = used_windows(std::vector<bool>(windows.size(), true));
    CorrelatePairs(corr, windows, ids, valid, pairs, step, shift, enhanced_frame, [&](int s, const cv::Mat& cross) {
      thread_local cv::Mat plane;
      const size_t i = size_t(ids[s]);
      corr.Plane(cross, 1, &plane);
      const Peak pk = FindPeak(plane, margin2, shift[i]);
      if (!pk.ok || pk.ratio < options.min_peak_ratio) return;
      per[i].emplace_back(pk.d.x() + shift[i].x(), pk.d.y() + shift[i].y(), pk.ratio);
      cvals[i].push_back(pk.value);
    });
    for (size_t i = 0; i < windows.size(); ++i) {
      if (per[i].size() < 3) continue;
      std::vector<double> xs, ys, rs;
      for (const auto& v : per[i]) xs.push_back(v.x()), ys.push_back(v.y()), rs.push_back(v.z());
      disp[i] = Eigen::Vector2d(Quantile(xs, 0.5), Quantile(ys, 0.5));
      ratio[i] = Quantile(rs, 0.5);
      corr_value[i] = Quantile(cvals[i], 0.5);
      npairs[i] = int(per[i].size());
    }
  }
  enhanced.release();
  rep.seconds_correlation = Seconds(t_corr);

  // ---- vectors and validation
  result.vectors.resize(windows.size());
  std::vector<Eigen::Vector2d> candidate(windows.size(), Eigen::Vector2d(kNaN, kNaN));
  for (size_t i = 0; i < windows.size(); ++i) {
    const Window& w = windows[i];
    LspivVector& v = result.vectors[i];
    v.id = int(i);
    v.col = int(i % gc);
    v.row = int(i / gc);
    const Eigen::Vector2d centre = g.CellCenter(w.x0 + 0.5 * (W - 1), w.y0 + 0.5 * (W - 1));
    v.position_in_world = Eigen::Vector3d(centre.x(), centre.y(), level);
    v.valid_fraction = w.valid_fraction;
    v.pairs = npairs[i];
    v.peak_ratio = ratio[i];
    v.correlation = corr_value[i];
    if (!w.active) {
      v.status = "outside_water";
      continue;
    }
    if (!disp[i].allFinite()) {
      v.status = "no_peak";
      continue;
    }
    v.displacement_px = disp[i];
    v.velocity_m_s = Eigen::Vector2d(disp[i].x(), -disp[i].y()) * g.cell_size_m / wdt[i];
    v.speed_m_s = v.velocity_m_s.norm();
    v.direction_deg = Azimuth(v.velocity_m_s);
    if (v.peak_ratio < options.min_peak_ratio) v.status = "peak_ratio";
    else if (v.correlation < options.min_correlation) v.status = "correlation";
    else if (v.speed_m_s < options.min_speed_m_s || v.speed_m_s > options.max_speed_m_s) v.status = "speed";
    if (v.status == "kept") candidate[i] = disp[i];
  }
  {
    const std::vector<bool> bad =
        MedianTest(candidate, gc, gr, options.median_test_threshold, options.median_test_epsilon_px);
    for (size_t i = 0; i < windows.size(); ++i)
      if (bad[i]) result.vectors[i].status = "median_test";
  }
  Eigen::Vector2d sum_dir = Eigen::Vector2d::Zero();
  for (const LspivVector& v : result.vectors)
    if (v.status == "kept") sum_dir += v.velocity_m_s.normalized();
  rep.main_direction_deg = options.main_direction_deg >= 0 ? options.main_direction_deg : Azimuth(sum_dir);
  std::vector<double> speeds, disps;
  for (LspivVector& v : result.vectors) {
    if (v.status == "kept" && AngleDiffDeg(v.direction_deg, rep.main_direction_deg) > options.max_direction_deviation_deg)
      v.status = "direction";
    if (v.status == "kept") {
      ++rep.vectors_kept;
      speeds.push_back(v.speed_m_s);
      disps.push_back(v.displacement_px.norm());
    } else if (v.status != "outside_water") {
      ++rep.rejected_by[v.status];
    }
  }
  if (!speeds.empty()) {
    rep.speed_median_m_s = Quantile(speeds, 0.5);
    rep.speed_p10_m_s = Quantile(speeds, 0.1);
    rep.speed_p90_m_s = Quantile(speeds, 0.9);
    rep.displacement_median_px = Quantile(disps, 0.5);
  }
  rep.seconds_total = Seconds(t_start);
  rep.frames_per_second = rep.seconds_total > 0 ? delivered / rep.seconds_total : 0;
  for (const std::string& w : rep.warnings) LogWarning("lspiv: {}", w);
  LogInfo("lspiv: {} frames, step {} ({} pairs, {:.3f} s), {} of {} water windows kept, median speed {:.3f} m/s, "
          "{:.1f} frames/s",
          frames.size(), step, pairs.size(), dt, rep.vectors_kept, active, rep.speed_median_m_s, rep.frames_per_second);
  return result;
}

void RequireVectors(const LspivReport& report) {
  if (report.vectors_kept > 0) return;
  std::string why;
  for (const auto& [k, n] : report.rejected_by) why += fmt::format("{}{}: {}", why.empty() ? "" : ", ", k, n);
  ThrowProcessing("lspiv: no vector passed the validation ({} windows; rejected by {}); see summary.json", report.windows,
                  why.empty() ? "none" : why);
}

namespace {

std::string F(double v, int digits) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : std::string(""); }

void WritePng(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) ThrowProcessing("{}: PNG encoding failed", path);
  WriteFileAtomic(path, std::string(buf.begin(), buf.end()));
}

// BGR of a speed on a blue -> green -> yellow -> red scale between 0 and vmax.
cv::Scalar SpeedColour(double v, double vmax) {
  const double t = std::clamp(v / std::max(1e-9, vmax), 0.0, 1.0);
  const double r = std::clamp(2 * t, 0.0, 1.0), gch = std::clamp(t < 0.5 ? 2 * t : 2 - 2 * t + 0.5, 0.0, 1.0),
               b = std::clamp(1 - 2 * t, 0.0, 1.0);
  return cv::Scalar(255 * b, 255 * gch, 255 * r);
}

}  // namespace

void WriteLspivOutputs(const std::string& dir, const Json& effective_options, const LspivResult& r,
                       const Camera& camera, const Rigid3d& cam_from_world, const std::string& crs, const Json& extra) {
  EnsureDirectory(dir);
  const OrthoGrid& g = r.grid;
  const double dt = r.report.pair_interval_s;
  {
    std::vector<std::vector<std::string>> rows;
    for (const LspivVector& v : r.vectors) {
      if (v.status == "outside_water") continue;
      rows.push_back({std::to_string(v.id), F(v.position_in_world.x(), 4), F(v.position_in_world.y(), 4),
                      F(v.position_in_world.z(), 4), F(v.velocity_m_s.x(), 5), F(v.velocity_m_s.y(), 5),
                      F(v.speed_m_s, 5), F(v.direction_deg, 2), std::to_string(v.col), std::to_string(v.row),
                      F(v.displacement_px.x(), 3), F(v.displacement_px.y(), 3), F(v.peak_ratio, 3), F(v.correlation, 4),
                      std::to_string(v.pairs), F(v.valid_fraction, 3), v.status});
    }
    WriteCsv(JoinPath(dir, "velocities.csv"),
             {"track_id", "X", "Y", "Z", "vx_m_s", "vy_m_s", "speed_m_s", "direction_deg", "col", "row", "dx_px", "dy_px",
              "peak_ratio", "correlation", "pairs", "water_fraction", "status"},
             rows);
  }
  const int epsg = crs.empty() ? 0 : EpsgCodeOf(crs);
  {
    // Vector grid: one cell per window, centred on the window centres.
    GeoRaster gr;
    gr.cell_size_m = r.grid_step_px * g.cell_size_m;
    gr.cols = r.grid_cols;
    gr.rows = r.grid_rows;
    gr.epsg = epsg;
    if (!r.vectors.empty()) {
      const Eigen::Vector3d& p0 = r.vectors.front().position_in_world;
      gr.x_min = p0.x() - 0.5 * gr.cell_size_m;
      gr.y_max = p0.y() + 0.5 * gr.cell_size_m;
    }
    const size_t n = size_t(gr.cols) * gr.rows;
    std::vector<GeoRasterBand> bands = {{"vx_m_s", std::vector<float>(n), true, -9999.0f},
                                        {"vy_m_s", std::vector<float>(n), true, -9999.0f},
                                        {"speed_m_s", std::vector<float>(n), true, -9999.0f},
                                        {"peak_ratio", std::vector<float>(n), true, -9999.0f}};
    for (size_t i = 0; i < n && i < r.vectors.size(); ++i) {
      const LspivVector& v = r.vectors[i];
      const bool ok = v.status == "kept";
      bands[0].values[i] = ok ? float(v.velocity_m_s.x()) : -9999.0f;
      bands[1].values[i] = ok ? float(v.velocity_m_s.y()) : -9999.0f;
      bands[2].values[i] = ok ? float(v.speed_m_s) : -9999.0f;
      bands[3].values[i] = v.status == "outside_water" ? -9999.0f : float(v.peak_ratio);
    }
    gr.bands = std::move(bands);
    WriteGeoTiff(JoinPath(dir, "velocity_grid.tif"), gr);
  }
  {
    Json fc;
    fc["type"] = "FeatureCollection";
    if (epsg > 0) fc["crs"] = {{"type", "name"}, {"properties", {{"name", fmt::format("urn:ogc:def:crs:EPSG::{}", epsg)}}}};
    Json feats = Json::array();
    for (const LspivVector& v : r.vectors) {
      if (v.status != "kept") continue;
      feats.push_back({{"type", "Feature"},
                       {"geometry", {{"type", "Point"}, {"coordinates", {v.position_in_world.x(), v.position_in_world.y()}}}},
                       {"properties", {{"id", v.id}, {"vx_m_s", v.velocity_m_s.x()}, {"vy_m_s", v.velocity_m_s.y()},
                                       {"speed_m_s", v.speed_m_s}, {"direction_deg", v.direction_deg},
                                       {"peak_ratio", v.peak_ratio}}}});
    }
    fc["features"] = feats;
    WriteJsonFile(JoinPath(dir, "vectors.geojson"), fc);
  }
  {
    GeoRaster o;
    o.x_min = g.x_min;
    o.y_max = g.y_max;
    o.cell_size_m = g.cell_size_m;
    o.cols = g.cols;
    o.rows = g.rows;
    o.epsg = epsg;
    o.byte_bands = true;
    cv::Mat f;
    r.first_ortho.convertTo(f, CV_32F);
    GeoRasterBand grey{"grey", std::vector<float>(f.begin<float>(), f.end<float>())};
    cv::Mat a;
    r.valid.convertTo(a, CV_32F);
    GeoRasterBand alpha{"alpha (255 = water seen by the camera)", std::vector<float>(a.begin<float>(), a.end<float>())};
    alpha.alpha = true;
    o.bands = {std::move(grey), std::move(alpha)};
    WriteGeoTiff(JoinPath(dir, "ortho_first.tif"), o);
  }
  double vmax = r.report.speed_p90_m_s * 1.2;
  if (!(vmax > 0)) vmax = 1;
  const double arrow_s = dt > 0 ? 0.8 * r.grid_step_px * g.cell_size_m / std::max(1e-9, r.report.speed_median_m_s) : 1;
  {
    cv::Mat pic;
    cv::cvtColor(r.first_ortho, pic, cv::COLOR_GRAY2BGR);
    for (const LspivVector& v : r.vectors) {
      if (v.status == "outside_water") continue;
      const Eigen::Vector2d c0 = g.CellOf(v.position_in_world.head<2>());
      if (v.status != "kept") {
        cv::circle(pic, cv::Point2d(c0.x(), c0.y()), 2, cv::Scalar(0, 0, 200), -1, cv::LINE_AA);
        continue;
      }
      const Eigen::Vector2d c1 = g.CellOf(v.position_in_world.head<2>() + v.velocity_m_s * arrow_s);
      cv::arrowedLine(pic, cv::Point2d(c0.x(), c0.y()), cv::Point2d(c1.x(), c1.y()), SpeedColour(v.speed_m_s, vmax), 1,
                      cv::LINE_AA, 0, 0.25);
    }
    WritePng(JoinPath(dir, "ortho_first.png"), pic);
  }
  if (!r.first_frame.empty()) {
    cv::Mat pic = r.first_frame.clone();
    const Eigen::Matrix3d R = cam_from_world.R();
    for (const LspivVector& v : r.vectors) {
      if (v.status != "kept") continue;
      const Eigen::Vector3d p1 = v.position_in_world + Eigen::Vector3d(v.velocity_m_s.x(), v.velocity_m_s.y(), 0) * arrow_s;
      const Eigen::Vector2d a = camera.Project(R * v.position_in_world + cam_from_world.translation);
      const Eigen::Vector2d b = camera.Project(R * p1 + cam_from_world.translation);
      if (!a.allFinite() || !b.allFinite()) continue;
      cv::arrowedLine(pic, cv::Point2d(a.x(), a.y()), cv::Point2d(b.x(), b.y()), SpeedColour(v.speed_m_s, vmax), 2,
                      cv::LINE_AA, 0, 0.25);
    }
    WritePng(JoinPath(dir, "vectors_frame.png"), pic);
  }
  Json summary = r.report.ToJson();
  summary["extra"] = extra;
  summary["method"] = "lspiv";
  WriteJsonFile(JoinPath(dir, "summary.json"), summary);
  WriteJsonFile(JoinPath(dir, "options.json"), effective_options);
}

}  // namespace rivermetry
