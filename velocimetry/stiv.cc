#include "velocimetry/stiv.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/constants.h"
#include "core/csv.h"
#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "core/profile.h"

namespace rivermetry {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// Azimuth (degrees clockwise from north) of an east/north vector.
double Azimuth(const Eigen::Vector2d& v) {
  double a = std::atan2(v.x(), v.y()) * kRadToDeg;
  return a < 0 ? a + 360 : a;
}

// Clipped grey levels (the sensor saturated or crushed): such samples carry no texture.
constexpr float kDarkClip = 2.0f, kBrightClip = 253.0f;
// The pyramid aims at streaks moving at most this many columns per row (a streak at 45° is 1).
constexpr double kMaxLevelSlope = 1.2;
// A pyramid level keeps at least this many columns / rows.
constexpr int kMinLevelSize = 32;

}  // namespace

void StivOptions::Check() const {
  RM_CHECK_OPTION(section_line.empty() || section_line.size() == 4, "section_line (x0,y0,x1,y1)", section_line.size());
  for (double v : section_line) RM_CHECK_OPTION(std::isfinite(v), "section_line", v);
  RM_CHECK_OPTION(stations >= 1 && stations <= 1000, "stations", stations);
  RM_CHECK_OPTION(station_spacing_m >= 0 && std::isfinite(station_spacing_m), "station_spacing_m", station_spacing_m);
  RM_CHECK_OPTION(flow_azimuth_deg < 360 && std::isfinite(flow_azimuth_deg), "flow_azimuth_deg", flow_azimuth_deg);
  RM_CHECK_OPTION(line_length_m >= 0.1 && line_length_m <= 1000, "line_length_m", line_length_m);
  RM_CHECK_OPTION(band_lines >= 1 && band_lines <= 25 && band_lines % 2 == 1,
                  "band_lines (odd, 1-25: the station's own line and pairs on both sides)", band_lines);
  RM_CHECK_OPTION(band_width_m >= 0 && band_width_m <= 1000, "band_width_m", band_width_m);
  RM_CHECK_OPTION(sample_spacing_m >= 0 && std::isfinite(sample_spacing_m), "sample_spacing_m", sample_spacing_m);
  RM_CHECK_OPTION(max_samples >= 16 && max_samples <= 8192, "max_samples", max_samples);
  RM_CHECK_OPTION(min_inside_fraction > 0 && min_inside_fraction <= 1, "min_inside_fraction", min_inside_fraction);
  RM_CHECK_OPTION(max_incidence_deg > 0 && max_incidence_deg < 90, "max_incidence_deg", max_incidence_deg);
  RM_CHECK_OPTION(max_sti_frames >= 2 * kMinLevelSize && max_sti_frames <= 100000, "max_sti_frames", max_sti_frames);
  RM_CHECK_OPTION(min_frames >= 8 && min_frames <= max_sti_frames, "min_frames", min_frames);
  RM_CHECK_OPTION(method == "tensor" || method == "fft" || method == "xcorr", "method", method);
  RM_CHECK_OPTION(smoothing_px >= 0 && smoothing_px <= 10, "smoothing_px", smoothing_px);
  // The structure tensor leaves a border of ceil(2 sigma) + 1 rows: a shorter STI has no coherence to measure.
  const int border = std::max(2, int(std::ceil(2 * smoothing_px)) + 1);
  if (min_frames < 2 * border + 3)
    ThrowInput("option min_frames = {} is too few for smoothing_px = {}: the orientation needs at least {} frames "
               "(raise min_frames or lower smoothing_px)",
               min_frames, smoothing_px, 2 * border + 3);
  RM_CHECK_OPTION(min_coherence >= 0 && min_coherence < 1, "min_coherence", min_coherence);
  RM_CHECK_OPTION(min_correlation >= 0 && min_correlation < 1, "min_correlation", min_correlation);
  RM_CHECK_OPTION(min_texture_std >= 0 && std::isfinite(min_texture_std), "min_texture_std", min_texture_std);
  RM_CHECK_OPTION(max_saturated_fraction >= 0 && max_saturated_fraction <= 1, "max_saturated_fraction",
                  max_saturated_fraction);
  RM_CHECK_OPTION(min_speed_m_s >= 0 && min_speed_m_s < max_speed_m_s, "min_speed_m_s", min_speed_m_s);
  RM_CHECK_OPTION(std::isfinite(max_speed_m_s), "max_speed_m_s", max_speed_m_s);
  RM_CHECK_OPTION(min_registered_fraction >= 0 && min_registered_fraction <= 1, "min_registered_fraction",
                  min_registered_fraction);
}

Json StivReport::ToJson() const {
  Json j;
  j["frames"] = {{"path", frames.path},
                 {"width", frames.width},
                 {"height", frames.height},
                 {"container_frame_rate_hz", frames.container_frame_rate_hz},
                 {"effective_frame_rate_hz", frames.effective_frame_rate_hz},
                 {"timestamps_from_container", frames.timestamps_from_container},
                 {"frames_read", frames.frames_read},
                 {"frames_delivered", frames.frames_delivered},
                 {"duplicates_dropped", frames.duplicates_dropped},
                 {"failed_reads_recovered", frames.failed_reads_recovered},
                 {"non_monotonic_timestamps", frames.non_monotonic_timestamps},
                 {"min_frame_gap_s", frames.min_frame_gap_s},
                 {"max_frame_gap_s", frames.max_frame_gap_s}};
  j["coregistration"] = {{"frames", coregistration.frames},
                         {"registered", coregistration.registered},
                         {"failed", coregistration.failed},
                         {"stable_template_error_mean_px", coregistration.template_error_mean_px}};
  Json counts = Json::object();
  for (const auto& [k, v] : status_counts) counts[k] = v;
  j["lines"] = {{"total", lines}, {"kept", kept}, {"status", counts}};
  j["timing_s"] = {{"total", seconds_total},           {"sampling", seconds_sampling},
                   {"coregistration", seconds_coregistration}, {"orientation", seconds_orientation},
                   {"decode_thread_busy", frames.decode_seconds}, {"frames_per_second", frames_per_second}};
  return j;
}

// ---------------------------------------------------------------------------------------------- lines

std::vector<StivLine> PlaceStivLines(const StivOptions& o) {
  std::vector<StivLine> lines;
  if (!o.lines_csv.empty()) {
    const CsvTable t = CsvTable::Read(o.lines_csv);
    int c[4];
    const char* names[4] = {"x0", "y0", "x1", "y1"};
    for (int k = 0; k < 4; ++k) {
      c[k] = t.Find(names[k]);
      if (c[k] < 0) ThrowInput("{}: missing column '{}' (search lines need x0,y0,x1,y1 in world metres)", o.lines_csv,
                               names[k]);
    }
    const int cid = t.Find("id");
    for (size_t r = 0; r < t.rows(); ++r) {
      StivLine l;
      l.id = int(r) + 1;
      if (cid >= 0) {
        const double id = t.Number(r, cid);
        if (!(id >= 0 && id < 1e9 && id == std::floor(id)))
          ThrowInput("{}:{}: line id '{}' is not a non-negative integer", o.lines_csv, t.LineOf(r), t.Cell(r, cid));
        l.id = int(id);
      }
      l.start_in_world = {t.Number(r, c[0]), t.Number(r, c[1])};
      l.end_in_world = {t.Number(r, c[2]), t.Number(r, c[3])};
      if (!l.start_in_world.allFinite() || !l.end_in_world.allFinite())
        ThrowInput("{}:{}: non-finite line coordinate", o.lines_csv, t.LineOf(r));
      if (l.Length() < 0.1)
        ThrowInput("{}:{}: line {} is {:.3f} m long (at least 0.1 m)", o.lines_csv, t.LineOf(r), l.id, l.Length());
      for (const StivLine& other : lines)
        if (other.id == l.id) ThrowInput("{}:{}: line id {} given twice", o.lines_csv, t.LineOf(r), l.id);
      lines.push_back(l);
    }
    if (lines.empty()) ThrowInput("{}: no search lines (a header but no rows)", o.lines_csv);
    return lines;
  }
  Eigen::Vector2d a, b;
  std::string what;
  if (!o.section_profile_csv.empty()) {
    const ProfileTable table = ReadProfileTable(o.section_profile_csv);
    const ProfileTableSection& s = table.Select(o.section_id);
    if (s.points.size() < 2) ThrowInput("{}: the section has {} point(s)", o.section_profile_csv, s.points.size());
    a = s.points.front().point_in_world.head<2>();
    b = s.points.back().point_in_world.head<2>();
    what = o.section_profile_csv;
  } else if (o.section_line.size() == 4) {
    a = {o.section_line[0], o.section_line[1]};
    b = {o.section_line[2], o.section_line[3]};
    what = "option section_line";
  } else {
    ThrowInput("stiv: no search lines: give a lines CSV (lines_csv), a section profile (section_profile_csv) or a "
               "section line (section_line = x0,y0,x1,y1)");
  }
  const double length = (b - a).norm();
  if (!(length >= 0.2)) ThrowInput("{}: the section line is {:.3f} m long", what, length);
  const Eigen::Vector2d u = (b - a) / length;
  Eigen::Vector2d d(-u.y(), u.x());  // the section's normal
  if (o.flow_azimuth_deg >= 0) {
    d = {std::sin(o.flow_azimuth_deg * kDegToRad), std::cos(o.flow_azimuth_deg * kDegToRad)};
    if (std::abs(d.dot(u)) > std::cos(30 * kDegToRad))
      ThrowInput("{}: flow_azimuth_deg = {} runs within 30 degrees of the section line (azimuth {:.1f}): lines along "
                 "the section would not measure the flow across it",
                 what, o.flow_azimuth_deg, Azimuth(u));
  }
  std::vector<double> stations;
  if (o.station_spacing_m > 0) {
    for (double s = o.station_spacing_m / 2; s <= length; s += o.station_spacing_m) stations.push_back(s);
    if (stations.size() > 1000)
      ThrowInput("{}: station_spacing_m = {} gives {} stations on a {:.1f} m section (1000 at most)", what,
                 o.station_spacing_m, stations.size(), length);
  } else {
    for (int i = 0; i < o.stations; ++i) stations.push_back((i + 0.5) / o.stations * length);
  }
  for (size_t i = 0; i < stations.size(); ++i) {
    StivLine l;
    l.id = int(i) + 1;
    l.station_m = stations[i];
    const Eigen::Vector2d c = a + stations[i] * u;
    l.start_in_world = c - 0.5 * o.line_length_m * d;
    l.end_in_world = c + 0.5 * o.line_length_m * d;
    lines.push_back(l);
  }
  return lines;
}

// ---------------------------------------------------------------------------------------------- STI

cv::Mat ResampleStiToUniformTime(const cv::Mat& rows, const std::vector<double>& t, double* dt_s,
                                 double shift_px_per_s) {
  RM_CHECK(rows.type() == CV_32F && size_t(rows.rows) == t.size() && t.size() >= 2);
  std::vector<double> gaps;
  for (size_t i = 1; i < t.size(); ++i) {
    RM_CHECK(t[i] > t[i - 1]);
    gaps.push_back(t[i] - t[i - 1]);
  }
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  const double dt = gaps[gaps.size() / 2];
  const int n = int(std::floor((t.back() - t.front()) / dt + 1e-9)) + 1;
  const int cols = rows.cols;
  cv::Mat out(n, cols, CV_32F);
  // A row shifted by `shift` columns, linear between columns, the edge value beyond the ends.
  const auto shifted = [cols](const float* r, double shift, int c) {
    const double x = std::clamp(c - shift, 0.0, cols - 1.0);
    const int c0 = std::min(int(x), cols - 2);
    const double w = x - c0;
    return (1 - w) * r[c0] + w * r[c0 + 1];
  };
  size_t k = 0;
  for (int i = 0; i < n; ++i) {
    const double ti = t.front() + i * dt;
    while (k + 2 < t.size() && t[k + 1] < ti) ++k;
    const double w = std::clamp((ti - t[k]) / (t[k + 1] - t[k]), 0.0, 1.0);
    const float* r0 = rows.ptr<float>(int(k));
    const float* r1 = rows.ptr<float>(int(k) + 1);
    float* o = out.ptr<float>(i);
    if (shift_px_per_s == 0 || w < 1e-9 || w > 1 - 1e-9) {
      for (int c = 0; c < cols; ++c) o[c] = float((1 - w) * r0[c] + w * r1[c]);
    } else {
      // Motion-compensated: both neighbours moved along the streaks to time ti, then blended.
      const double s0 = shift_px_per_s * (ti - t[k]), s1 = -shift_px_per_s * (t[k + 1] - ti);
      for (int c = 0; c < cols; ++c) o[c] = float((1 - w) * shifted(r0, s0, c) + w * shifted(r1, s1, c));
    }
  }
  *dt_s = dt;
  return out;
}

void FilterSti(cv::Mat* sti, const StivOptions& o) {
  if (o.remove_temporal_mean) {
    cv::Mat col_mean;
    cv::reduce(*sti, col_mean, 0, cv::REDUCE_AVG);
    for (int r = 0; r < sti->rows; ++r) sti->row(r) -= col_mean;
  }
  if (o.remove_row_mean) {
    cv::Mat row_mean;
    cv::reduce(*sti, row_mean, 1, cv::REDUCE_AVG);
    for (int c = 0; c < sti->cols; ++c) sti->col(c) -= row_mean;
  }
}

namespace {

// Box average of `a` columns and `b` rows (INTER_AREA with integer factors is exactly that).
cv::Mat Decimate(const cv::Mat& sti, int a, int b) {
  if (a == 1 && b == 1) return sti;
  const int cols = sti.cols / a, rows = sti.rows / b;
  cv::Mat out;
  cv::resize(sti(cv::Rect(0, 0, cols * a, rows * b)), out, cv::Size(cols, rows), 0, 0, cv::INTER_AREA);
  return out;
}

struct LevelEstimate {
  double slope = 0;        // columns per row at this level
  double coherence = 0;
  double concentration = 0;
};

// Structure tensor summed over the image (away from the border): total least squares streak orientation.
LevelEstimate TensorSlope(const cv::Mat& img, double sigma) {
  // A new matrix: Decimate returns the STI itself at level (1, 1), which an in-place blur would change for the
  // caller (and for every later estimate).
  cv::Mat sm;
  if (sigma > 0) cv::GaussianBlur(img, sm, cv::Size(0, 0), sigma, sigma, cv::BORDER_REFLECT);
  else sm = img;
  cv::Mat gx, gy;
  cv::Scharr(sm, gx, CV_32F, 1, 0);
  cv::Scharr(sm, gy, CV_32F, 0, 1);
  const int m = std::max(2, int(std::ceil(2 * sigma)) + 1);
  LevelEstimate e;
  if (img.cols <= 2 * m + 2 || img.rows <= 2 * m + 2) return e;
  const cv::Rect in(m, m, img.cols - 2 * m, img.rows - 2 * m);
  const cv::Mat x = gx(in), y = gy(in);
  const double jxx = x.dot(x), jyy = y.dot(y), jxy = x.dot(y);
  const double trace = jxx + jyy;
  if (!(trace > 0)) return e;
  const double phi = 0.5 * std::atan2(2 * jxy, jxx - jyy);  // dominant gradient direction
  e.coherence = std::sqrt((jxx - jyy) * (jxx - jyy) + 4 * jxy * jxy) / trace;
  e.slope = -std::tan(phi);
  return e;
}

// Magnitude spectrum's angular profile (Fujita's 2D-FFT STIV): the gradient direction whose radial line through
// the origin carries the most spectral magnitude, within a band of wavenumbers.
LevelEstimate FftSlope(const cv::Mat& img) {
  LevelEstimate e;
  const int w = cv::getOptimalDFTSize(img.cols), h = cv::getOptimalDFTSize(img.rows);
  cv::Mat win;
  cv::createHanningWindow(win, img.size(), CV_32F);
  cv::Mat padded = cv::Mat::zeros(h, w, CV_32F);
  cv::Mat(img.mul(win)).copyTo(padded(cv::Rect(0, 0, img.cols, img.rows)));
  cv::Mat spec;
  cv::dft(padded, spec, cv::DFT_COMPLEX_OUTPUT);
  cv::Mat planes[2];
  cv::split(spec, planes);
  cv::Mat mag;
  cv::magnitude(planes[0], planes[1], mag);
  auto at = [&](double u, double v) {  // bilinear, periodic
    u = std::fmod(u + 10.0 * w, double(w));
    v = std::fmod(v + 10.0 * h, double(h));
    const int u0 = int(u), v0 = int(v);
    const int u1 = (u0 + 1) % w, v1 = (v0 + 1) % h;
    const double fu = u - u0, fv = v - v0;
    return (1 - fv) * ((1 - fu) * mag.at<float>(v0, u0) + fu * mag.at<float>(v0, u1)) +
           fv * ((1 - fu) * mag.at<float>(v1, u0) + fu * mag.at<float>(v1, u1));
  };
  // Radii in cycles per pixel: above the window's own blur (a few bins), below the smoothing's cut-off.
  const double r_min = std::max(3.0 / std::min(w, h), 0.02), r_max = 0.35;
  const double dr = 0.5 / std::max(w, h);
  const int n_angles = 720;
  std::vector<double> profile(n_angles);
  for (int k = 0; k < n_angles; ++k) {
    const double th = k * kPi / n_angles;
    const double c = std::cos(th), s = std::sin(th);
    double sum = 0;
    for (double r = r_min; r <= r_max; r += dr) sum += at(r * c * w, r * s * h);
    profile[k] = sum;
  }
  const int best = int(std::max_element(profile.begin(), profile.end()) - profile.begin());
  const double y0 = profile[(best + n_angles - 1) % n_angles], y1 = profile[best], y2 = profile[(best + 1) % n_angles];
  const double denom = y0 - 2 * y1 + y2;
  const double off = denom < 0 ? std::clamp(0.5 * (y0 - y2) / denom, -0.5, 0.5) : 0.0;
  const double th = (best + off) * kPi / n_angles;
  double mean = 0;
  for (double p : profile) mean += p / n_angles;
  e.concentration = mean > 0 ? y1 / mean : 0;
  e.slope = -std::tan(th);
  return e;
}

// Lag cross-correlation of the STI's rows (the streaks' displacement per time lag): C_tau(d) = sum over rows t
// and columns x of I(t, x) I(t + tau, x + d) (FFT of the zero-padded rows), normalised by the energies of the
// overlapping parts (so that a pure translation scores 1 at d = p tau). Unlike the orientation of the whole STI (tensor, fft), the position
// of this peak does not move when the texture's amplitude changes over time (renewal: patches fading in and
// out): a fading patch is a short, wide blob whose outline looks like a flat streak (too fast) to an
// orientation estimator, while its displacement from one row to the next stays exactly p.
class LagCorrelations {
 public:
  explicit LagCorrelations(const cv::Mat& sti) : n_(sti.cols), T_(sti.rows), m_(cv::getOptimalDFTSize(2 * sti.cols)) {
    cv::Mat padded = cv::Mat::zeros(T_, m_, CV_32F);
    sti.copyTo(padded(cv::Rect(0, 0, n_, T_)));
    cv::dft(padded, spec_, cv::DFT_ROWS | cv::DFT_COMPLEX_OUTPUT);
    cv::multiply(sti, sti, sq_);
    // Column energies of rows [0, T - tau) and [tau, T), updated lag by lag.
    e0_.assign(n_, 0.0);
    for (int t = 0; t < T_; ++t)
      for (int x = 0; x < n_; ++x) e0_[x] += sq_.at<float>(t, x);
    e1_ = e0_;
  }
  int cols() const { return n_; }
  // c[d + cols - 1] for d in (-cols, cols); lags are computed in increasing order, once each.
  const std::vector<float>& Lag(int tau) {
    while (int(c_.size()) < tau) Next();
    return c_[tau - 1];
  }
  double At(int tau, double d) {  // linear between integer d; -1 outside
    const std::vector<float>& c = Lag(tau);
    const double x = d + n_ - 1;
    if (!(x >= 0 && x <= 2.0 * n_ - 2)) return -1;
    const int i = std::min(int(x), 2 * n_ - 3);
    const double w = x - i;
    return (1 - w) * c[i] + w * c[i + 1];
  }

 private:
  void Next() {
    const int tau = int(c_.size()) + 1;
    cv::Mat cross = cv::Mat::zeros(1, m_, CV_32FC2), corr;
    auto* acc = cross.ptr<cv::Vec2f>();
    for (int t = 0; t + tau < T_; ++t) {
      const auto* a = spec_.ptr<cv::Vec2f>(t);
      const auto* b = spec_.ptr<cv::Vec2f>(t + tau);
      for (int k = 0; k < m_; ++k) {  // conj(a) * b
        acc[k][0] += a[k][0] * b[k][0] + a[k][1] * b[k][1];
        acc[k][1] += a[k][0] * b[k][1] - a[k][1] * b[k][0];
      }
    }
    cv::dft(cross, corr, cv::DFT_INVERSE | cv::DFT_REAL_OUTPUT | cv::DFT_SCALE);
    const float* last = sq_.ptr<float>(T_ - tau);
    const float* first = sq_.ptr<float>(tau - 1);
    for (int x = 0; x < n_; ++x) e0_[x] -= last[x], e1_[x] -= first[x];
    std::vector<double> p0(n_ + 1, 0.0), p1(n_ + 1, 0.0);  // prefix sums over columns
    for (int x = 0; x < n_; ++x) p0[x + 1] = p0[x] + e0_[x], p1[x + 1] = p1[x] + e1_[x];
    std::vector<float> c(2 * n_ - 1, 0.0f);
    const float* cr = corr.ptr<float>();
    for (int d = -(n_ - 1); d <= n_ - 1; ++d) {
      // Row t's columns [max(0, -d), min(n, n - d)) meet row t + tau's columns shifted by d.
      const int x0 = std::max(0, -d), x1 = std::min(n_, n_ - d);
      const double ea = p0[x1] - p0[x0], eb = p1[x1 + d] - p1[x0 + d];
      const double v = cr[d >= 0 ? d : m_ + d];
      c[d + n_ - 1] = ea > 0 && eb > 0 ? float(v / std::sqrt(ea * eb)) : 0.0f;
    }
    c_.push_back(std::move(c));
  }
  int n_, T_, m_;
  cv::Mat spec_, sq_;
  std::vector<double> e0_, e1_;
  std::vector<std::vector<float>> c_;
};

// Streak slope p (columns per row) from the lag correlations: p0 maximising the correlation summed over the
// first lags along d = p tau (every slope in the speed limits is tried: no aliasing, no first guess), then
// each lag's peak near the running p tau refined to a fraction of a column (Gaussian through three points),
// over the lags whose peak stays above kMinLagCorrelation (the texture decorrelates: renewal), and p = the fit
// of d = p tau + c weighted by peak height (through the origin, weights x tau^2, with fewer than three lags).
constexpr double kMinLagCorrelation = 0.2;
constexpr double kXcorrHighPassPx = 8.0;

LevelEstimate XcorrSlope(const cv::Mat& sti, double p_max, double* lag1_peak, int* lags_used) {
  LevelEstimate e;
  *lag1_peak = 0;
  *lags_used = 0;
  const int n = sti.cols;
  // The overlap of two rows keeps at least half a line; the lags cover at most a third of the clip.
  const int max_lag = std::max(1, std::min(sti.rows / 3, 64));
  // Spatial high-pass along the line (a Gaussian of kXcorrHighPassPx columns subtracted): broad patches (foam)
  // fade in and out as a whole and give a broad, unreliable peak; a few of them fill a line.
  cv::Mat low;
  cv::GaussianBlur(sti, low, cv::Size(0, 1), kXcorrHighPassPx, 0, cv::BORDER_REFLECT);
  const cv::Mat src = sti - low;
  LagCorrelations lc(src);
  const double d_max = 0.5 * n;
  p_max = std::min(p_max, d_max);
  const int coarse_lags = std::min(max_lag, 4);
  double best = -1e300, p0 = 0;
  const double step = 0.25 / coarse_lags;
  for (double p = -p_max; p <= p_max; p += step) {
    double sum = 0;
    for (int tau = 1; tau <= coarse_lags; ++tau) sum += lc.At(tau, p * tau);
    if (sum > best) best = sum, p0 = p;
  }
  double num = 0, den = 0, p = p0;
  double sw = 0, st = 0, sd = 0, stt = 0, std_ = 0;  // weighted sums for the fit with an offset
  for (int tau = 1; tau <= max_lag; ++tau) {
    if (std::abs(p * tau) > d_max) break;
    const std::vector<float>& c = lc.Lag(tau);
    // Climb to the local maximum from the prediction.
    int i = int(std::lround(p * tau)) + n - 1;
    i = std::clamp(i, 1, 2 * n - 3);
    for (int it = 0; it < 2 * n; ++it) {
      if (i > 1 && c[i - 1] > c[i]) --i;
      else if (i < 2 * n - 3 && c[i + 1] > c[i]) ++i;
      else break;
    }
    const double y0 = c[i - 1], y1 = c[i], y2 = c[i + 1];
    if (tau == 1) *lag1_peak = y1;
    if (y1 < kMinLagCorrelation) break;
    double off = 0;
    if (y0 > 0 && y2 > 0) {  // Gaussian peak through three points
      const double l0 = std::log(y0), l1 = std::log(y1), l2 = std::log(y2);
      const double den2 = l0 - 2 * l1 + l2;
      if (den2 < 0) off = 0.5 * (l0 - l2) / den2;
    } else {
      const double den2 = y0 - 2 * y1 + y2;
      if (den2 < 0) off = 0.5 * (y0 - y2) / den2;
    }
    const double d = i - (n - 1) + std::clamp(off, -0.5, 0.5);
    num += y1 * tau * d;
    den += y1 * tau * double(tau);
    p = num / den;
    ++*lags_used;
    sw += y1, st += y1 * tau, sd += y1 * d, stt += y1 * tau * double(tau), std_ += y1 * tau * d;
  }
  // With three lags or more, d = p tau + c: the offset c takes up the pull of what does not move (compression
  // blocks, the fixed sampling of the pixels) on the peaks of the short lags, which would bias p towards 0.
  const double det = sw * stt - st * st;
  if (*lags_used >= 3 && det > 0) e.slope = (sw * std_ - st * sd) / det;
  else e.slope = den > 0 ? num / den : p0;
  return e;
}

int PowerOfTwoAtLeast(double x, int cap) {
  int a = 1;
  while (a < cap && a < x) a *= 2;
  return a;
}

}  // namespace

StiOrientation EstimateStiOrientation(const cv::Mat& sti, double dt_s, double ds_m, const StivOptions& o) {
  RM_CHECK(sti.type() == CV_32F && dt_s > 0 && ds_m > 0);
  int a_max = 1;
  while (a_max < 16 && sti.cols / (2 * a_max) >= kMinLevelSize) a_max *= 2;
  int b_max = 1;
  while (b_max < 16 && sti.rows / (2 * b_max) >= kMinLevelSize) b_max *= 2;
  // Coarse to fine: a first slope where fast texture is not aliased, then the level where the streaks move
  // about one sample per row, until the level stops changing.
  int a = a_max, b = 1;
  LevelEstimate e;
  double slope_full = 0;
  for (int iter = 0; iter < 4; ++iter) {
    e = TensorSlope(Decimate(sti, a, b), o.smoothing_px);
    slope_full = e.slope * a / b;
    int na = PowerOfTwoAtLeast(std::abs(slope_full) / kMaxLevelSlope, a_max), nb = 1;
    if (na == 1)
      while (nb < b_max && std::abs(slope_full) * 2 * nb <= kMaxLevelSlope) nb *= 2;
    if ((na == a && nb == b) || iter == 3) break;
    a = na;
    b = nb;
  }
  StiOrientation r;
  r.coherence = e.coherence;
  r.column_factor = a;
  r.row_factor = b;
  if (o.method == "fft") {
    const LevelEstimate f = FftSlope(Decimate(sti, a, b));
    r.concentration = f.concentration;
    slope_full = f.slope * a / b;
  } else if (o.method == "xcorr") {
    const LevelEstimate x = XcorrSlope(sti, o.max_speed_m_s * dt_s / ds_m, &r.correlation, &r.lags);
    slope_full = x.slope;
    r.column_factor = r.row_factor = 1;
  }
  r.slope_px = slope_full;
  r.speed_m_s = slope_full * ds_m / dt_s;
  r.angle_deg = std::atan(slope_full) * kRadToDeg;
  return r;
}

// ---------------------------------------------------------------------------------------------- run

namespace {

// Bilinear sample of an 8-bit frame at a (distorted) pixel; false outside the image.
inline bool Bilinear(const cv::Mat& img, double x, double y, float* v) {
  if (!(x >= 0 && y >= 0 && x <= img.cols - 1 && y <= img.rows - 1)) return false;
  const int x0 = std::min(int(x), img.cols - 2), y0 = std::min(int(y), img.rows - 2);
  const double fx = x - x0, fy = y - y0;
  const uint8_t* r0 = img.ptr<uint8_t>(y0) + x0;
  const uint8_t* r1 = img.ptr<uint8_t>(y0 + 1) + x0;
  *v = float((1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]));
  return true;
}

Eigen::Vector3d OnPlane(const Plane& plane, const Eigen::Vector2d& xy) {
  return {xy.x(), xy.y(), (plane.d - plane.normal.x() * xy.x() - plane.normal.y() * xy.y()) / plane.normal.z()};
}

struct LineSampling {
  std::vector<Eigen::Vector3d> points_in_world;
  std::vector<Eigen::Vector2d> ref_undistorted;  // K * normalised, first frame (co-registration)
  std::vector<Eigen::Vector2d> pixels;           // first frame
  std::vector<float> data;                       // rows x samples
  std::vector<double> times;
  int saturated = 0, rows_missing = 0;
};

// Samples along a line: spacing from the image's finest ground sampling along it (or the option), each
// sample's pixel in the first frame, the fraction in the image and the mask.
void LayOut(const StivLine& line, const PtvInputs& in, const StivOptions& o, StivLineResult* res, LineSampling* s) {
  const Rigid3d& pose = in.cam_from_world;
  const Eigen::Vector3d centre = CameraCenterInWorld(pose);
  const double len = line.Length();
  const Eigen::Vector2d d = line.Direction();
  double spacing = o.sample_spacing_m;
  if (spacing <= 0) {
    spacing = 1e300;
    const double step = 1e-3;
    for (int k = 0; k <= 10; ++k) {
      const Eigen::Vector2d p = line.start_in_world + (k / 10.0) * len * d;
      const Eigen::Vector2d u0 = in.camera.Project(pose.Apply(OnPlane(in.water_plane_in_world, p)));
      const Eigen::Vector2d u1 = in.camera.Project(pose.Apply(OnPlane(in.water_plane_in_world, p + step * d)));
      const double px = (u1 - u0).norm();
      if (std::isfinite(px) && px > 0) spacing = std::min(spacing, step / px);
    }
    if (!(spacing < 1e300))
      ThrowInput("stiv: line {} ({:.2f}, {:.2f}) -> ({:.2f}, {:.2f}) does not project into the camera", line.id,
                 line.start_in_world.x(), line.start_in_world.y(), line.end_in_world.x(), line.end_in_world.y());
  }
  int n = int(std::floor(len / spacing + 1e-9)) + 1;
  if (n > o.max_samples) n = o.max_samples;
  if (n < 16) n = 16;
  spacing = len / (n - 1);
  res->spacing_m = spacing;
  res->samples = n;
  const double cos_max = std::cos(o.max_incidence_deg * kDegToRad);
  const Eigen::Matrix3d K = in.camera.K();
  int inside = 0;
  for (int j = 0; j < n; ++j) {
    const Eigen::Vector3d w = OnPlane(in.water_plane_in_world, line.start_in_world + j * spacing * d);
    const Eigen::Vector3d pc = pose.Apply(w);
    const Eigen::Vector2d px = in.camera.Project(pc);
    const Eigen::Vector3d ray = (w - centre).normalized();
    const bool steep = std::abs(ray.dot(in.water_plane_in_world.normal)) >= cos_max;
    bool ok = steep && in.camera.IsInImage(px, 1.0);
    if (ok) ok = in.search_mask.at<uint8_t>(int(std::lround(px.y())), int(std::lround(px.x()))) > 0;
    inside += ok;
    s->points_in_world.push_back(w);
    s->pixels.push_back(px);
    s->ref_undistorted.push_back(pc.z() > 0 ? Eigen::Vector2d((K * (pc / pc.z())).head<2>())
                                            : Eigen::Vector2d::Constant(std::nan("")));
  }
  res->inside_fraction = double(inside) / n;
  res->pixels = s->pixels;
  if (res->inside_fraction < o.min_inside_fraction)
    ThrowInput("stiv: search line {} ({:.2f}, {:.2f}) -> ({:.2f}, {:.2f}) lies outside the water: {:.0f} % of its {} "
               "samples are in the image and the water mask (min_inside_fraction = {}); move or shorten it "
               "(line_length_m) or check the mask, the pose and the water level",
               line.id, line.start_in_world.x(), line.start_in_world.y(), line.end_in_world.x(),
               line.end_in_world.y(), 100 * res->inside_fraction, n, o.min_inside_fraction);
}

}  // namespace

StivResult RunStiv(const PtvInputs& inputs, const std::vector<StivLine>& lines, const StivOptions& o,
                   const FrameSourceOptions& frame_options, bool coregister,
                   const CoregistrationOptions& coregistration) {
  o.Check();
  frame_options.Check();
  inputs.camera.Check();
  const auto t_start = std::chrono::steady_clock::now();
  if (lines.empty()) ThrowInput("stiv: no search lines");
  if (inputs.search_mask.empty()) ThrowInput("stiv: no search mask given");
  if (inputs.search_mask.cols != inputs.camera.width || inputs.search_mask.rows != inputs.camera.height)
    ThrowInput("stiv: search mask {}x{} differs from the camera's image size {}x{}", inputs.search_mask.cols,
               inputs.search_mask.rows, inputs.camera.width, inputs.camera.height);
  RequireNonEmptyMask(inputs.search_mask, "stiv");
  StivResult result;
  result.search_mask = inputs.search_mask > 0;
  StivReport& rep = result.report;
  PtvInputs in = inputs;
  in.search_mask = result.search_mask;

  // Every station's band lines (the station's own line first, an InputError when it leaves the water; band
  // lines that leave it are dropped).
  std::vector<StivLineResult> band;
  std::vector<LineSampling> sampling;
  std::vector<size_t> station_of;
  for (size_t i = 0; i < lines.size(); ++i) {
    const StivLine& line = lines[i];
    const Eigen::Vector2d across(-line.Direction().y(), line.Direction().x());
    const double width = o.band_width_m > 0 ? o.band_width_m : 0.15 * line.Length();
    std::vector<double> offsets = {0.0};  // the station's own line, then pairs outwards (band_lines is odd)
    for (int k = 1; 2 * k < o.band_lines; ++k)
      for (double side : {-1.0, 1.0}) offsets.push_back(side * width * k / double(o.band_lines - 1));
    for (size_t k = 0; k < offsets.size(); ++k) {
      StivLine sub = line;
      sub.start_in_world += offsets[k] * across;
      sub.end_in_world += offsets[k] * across;
      StivLineResult r;
      r.line = sub;
      LineSampling ls;
      if (k == 0) {
        LayOut(sub, in, o, &r, &ls);
      } else {
        try {
          LayOut(sub, in, o, &r, &ls);
        } catch (const InputError&) {
          continue;  // this band line leaves the water: the others make the station
        }
      }
      r.center_in_world = OnPlane(in.water_plane_in_world, sub.Center());
      band.push_back(std::move(r));
      sampling.push_back(std::move(ls));
      station_of.push_back(i);
    }
  }
  const size_t nl = band.size();

  FrameSourceOptions fo = frame_options;
  fo.max_frames = fo.max_frames > 0 ? std::min(fo.max_frames, o.max_sti_frames) : o.max_sti_frames;
  FrameSource source(fo);
  if (source.width() != in.camera.width || source.height() != in.camera.height)
    ThrowInput("{}: frame size {}x{} differs from the camera's {}x{}", fo.path, source.width(), source.height(),
               in.camera.width, in.camera.height);
  const bool per_frame_poses = !in.cam_from_world_per_frame.empty();
  const bool use_coreg = coregister && !per_frame_poses;
  std::unique_ptr<Coregistration> coreg;
  const Eigen::Matrix3d K = in.camera.K(), K_inv = K.inverse();
  Frame frame;
  int seq = 0, registered = 0;
  std::vector<Eigen::Vector2d> px;
  Progress progress("stiv: frames", fo.max_frames > 0 ? fo.max_frames : source.report().container_frame_count,
                    "frames");
  while (source.Next(&frame)) {
    progress.Update(seq);
    ++seq;
    // The pixels of every line's samples in this frame.
    const Rigid3d* pose = nullptr;
    Eigen::Matrix3d frame_from_ref = Eigen::Matrix3d::Identity();
    bool ok = true;
    if (per_frame_poses) {
      const auto it = in.cam_from_world_per_frame.find(frame.index);
      ok = it != in.cam_from_world_per_frame.end();
      if (ok) pose = &it->second;
    } else if (use_coreg) {
      const auto t0 = std::chrono::steady_clock::now();
      if (!coreg) coreg = std::make_unique<Coregistration>(coregistration, in.camera, frame.gray, result.search_mask);
      const CoregistrationFrame cf = coreg->Register(frame.index, frame.gray);
      rep.seconds_coregistration += Seconds(t0);
      ok = cf.ok;
      if (ok) frame_from_ref = cf.ref_from_frame.inverse();
    }
    if (!ok) {
      for (auto& s : sampling) ++s.rows_missing;
      continue;
    }
    ++registered;
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = 0; i < nl; ++i) {
      LineSampling& s = sampling[i];
      const int n = band[i].samples;
      const size_t base = s.data.size();
      s.data.resize(base + n);
      float* row = s.data.data() + base;
      bool row_ok = true;
      for (int j = 0; j < n && row_ok; ++j) {
        Eigen::Vector2d p = s.pixels[j];
        if (pose) {
          p = in.camera.Project(pose->Apply(s.points_in_world[j]));
        } else if (use_coreg) {
          const Eigen::Vector3d u = frame_from_ref * s.ref_undistorted[j].homogeneous();
          p = in.camera.NormalizedToPixel((K_inv * (u / u.z())).head<2>());
        }
        row_ok = Bilinear(frame.gray, p.x(), p.y(), &row[j]);
        s.saturated += row[j] <= kDarkClip || row[j] >= kBrightClip;
      }
      if (!row_ok) {
        s.data.resize(base);
        ++s.rows_missing;
        continue;
      }
      s.times.push_back(frame.time_s);
    }
    rep.seconds_sampling += Seconds(t0);
  }
  progress.Update(seq);
  progress.Finish();
  rep.frames = source.report();
  result.first_frame = source.first_color();
  if (coreg) rep.coregistration = coreg->Summary();
  if (seq < o.min_frames)
    ThrowInput("{}: only {} usable frame(s); STIV needs at least min_frames = {}", fo.path, seq, o.min_frames);
  if ((per_frame_poses || use_coreg) && double(registered) / seq < o.min_registered_fraction)
    ThrowProcessing("stiv: only {} of {} frames have a {} (min_registered_fraction = {})", registered, seq,
                    per_frame_poses ? "pose" : "co-registration", o.min_registered_fraction);

  // Per line: uniform-time STI, filtering, quality, orientation (the lines in parallel).
  const auto t_orient = std::chrono::steady_clock::now();
  cv::parallel_for_(cv::Range(0, int(nl)), [&](const cv::Range& range) {
    for (int i = range.start; i < range.end; ++i) {
      StivLineResult& r = band[i];
      LineSampling& s = sampling[i];
      r.frames_used = int(s.times.size());
      const size_t values = s.data.size();
      r.saturated_fraction = values ? double(s.saturated) / double(values) : 1.0;
      if (r.frames_used < o.min_frames || double(r.frames_used) / seq < o.min_registered_fraction) {
        r.status = "unregistered";
        continue;
      }
      const cv::Mat raw(r.frames_used, r.samples, CV_32F, s.data.data());
      r.sti = ResampleStiToUniformTime(raw, s.times, &r.dt_s);
      FilterSti(&r.sti, o);
      cv::Scalar mean, sd;
      cv::meanStdDev(r.sti, mean, sd);
      r.texture_std = sd[0];
      if (r.saturated_fraction > o.max_saturated_fraction) {
        r.status = "saturated";
        continue;
      }
      if (r.texture_std < o.min_texture_std) {
        r.status = "no_texture";
        continue;
      }
      r.orientation = EstimateStiOrientation(r.sti, r.dt_s, r.spacing_m, o);
      // Frames missing (dropped, duplicated, unregistered): the rows between real frames were blended across
      // a streak's displacement, which biases the slope; blend them along the streaks found, and again.
      double max_gap = 0;
      for (size_t k = 1; k < s.times.size(); ++k) max_gap = std::max(max_gap, s.times[k] - s.times[k - 1]);
      for (int pass = 0; pass < 2 && max_gap > 1.5 * r.dt_s; ++pass) {
        r.sti = ResampleStiToUniformTime(raw, s.times, &r.dt_s, r.orientation.slope_px / r.dt_s);
        FilterSti(&r.sti, o);
        r.orientation = EstimateStiOrientation(r.sti, r.dt_s, r.spacing_m, o);
      }
      r.along_m_s = r.orientation.speed_m_s;
      const Eigen::Vector2d d = r.line.Direction();
      r.velocity_m_s = r.along_m_s * d;
      r.speed_m_s = std::abs(r.along_m_s);
      r.direction_deg = Azimuth(r.velocity_m_s);
      if (o.method == "xcorr" && (r.orientation.correlation < o.min_correlation || r.orientation.lags < 3))
        r.status = "low_correlation";
      else if (o.method != "xcorr" && r.orientation.coherence < o.min_coherence) r.status = "low_coherence";
      else if (r.speed_m_s < o.min_speed_m_s || r.speed_m_s > o.max_speed_m_s) r.status = "speed_limits";
      else r.status = "kept";
    }
  });
  rep.seconds_orientation = Seconds(t_orient);
  // Per station: its own line's result (STI, pixels) with the band's mean speed.
  result.lines.resize(lines.size());
  std::vector<std::vector<const StivLineResult*>> members(lines.size());
  for (size_t k = 0; k < nl; ++k) members[station_of[k]].push_back(&band[k]);
  for (size_t i = 0; i < lines.size(); ++i) {
    StivLineResult& r = result.lines[i];
    r = *members[i].front();
    r.line = lines[i];
    r.band_lines = int(members[i].size());
    std::vector<double> along;
    double correlation = 0, coherence = 0;
    std::map<std::string, int> reasons;
    for (const StivLineResult* m : members[i]) {
      if (m->status == "kept") {
        along.push_back(m->along_m_s);
        correlation += m->orientation.correlation;
        coherence += m->orientation.coherence;
      } else {
        ++reasons[m->status];
      }
    }
    r.band_kept = int(along.size());
    if (2 * r.band_kept < r.band_lines || along.empty()) {
      if (r.status == "kept") {  // the station's own line alone is not enough: the band's commonest reason
        int most = 0;
        for (const auto& [k, v] : reasons)
          if (v > most) most = v, r.status = k;
      }
      continue;
    }
    double mean = 0;
    for (double a : along) mean += a;
    mean /= double(along.size());
    double var = 0;
    for (double a : along) var += (a - mean) * (a - mean);
    r.band_std_m_s = along.size() > 1 ? std::sqrt(var / double(along.size() - 1)) : 0.0;
    r.along_m_s = mean;
    r.orientation.correlation = correlation / double(along.size());
    r.orientation.coherence = coherence / double(along.size());
    r.velocity_m_s = mean * lines[i].Direction();
    r.speed_m_s = std::abs(mean);
    r.direction_deg = Azimuth(r.velocity_m_s);
    r.status = r.speed_m_s < o.min_speed_m_s || r.speed_m_s > o.max_speed_m_s ? "speed_limits" : "kept";
  }
  rep.lines = int(lines.size());
  for (const auto& r : result.lines) {
    ++rep.status_counts[r.status];
    rep.kept += r.status == "kept";
  }
  if (rep.kept < rep.lines) {
    std::string counts;
    for (const auto& [k, v] : rep.status_counts)
      if (k != "kept") counts += fmt::format(" {}={}", k, v);
    LogWarning("stiv: {} of {} lines gave no velocity:{}", rep.lines - rep.kept, rep.lines, counts);
  }
  rep.seconds_total = Seconds(t_start);
  rep.frames_per_second = rep.seconds_total > 0 ? seq / rep.seconds_total : 0;
  LogInfo("stiv: {} frames, {} lines, {} kept, {:.1f} frames/s", seq, rep.lines, rep.kept, rep.frames_per_second);
  return result;
}

void RequireStivVelocities(const StivReport& rep) {
  if (rep.kept > 0) return;
  std::string counts;
  for (const auto& [k, v] : rep.status_counts) counts += fmt::format(" {}={}", k, v);
  ThrowProcessing("stiv: no search line gave a velocity ({} lines, {} frames; status:{})", rep.lines,
                  rep.frames.frames_delivered, counts);
}

// ---------------------------------------------------------------------------------------------- outputs

namespace {

std::string F(double v, int digits) { return std::isfinite(v) ? fmt::format("{:.{}f}", v, digits) : std::string(""); }

void WritePng(const std::string& path, const cv::Mat& img) {
  std::vector<uchar> buf;
  if (!cv::imencode(".png", img, buf)) ThrowProcessing("{}: PNG encoding failed", path);
  WriteFileAtomic(path, std::string(buf.begin(), buf.end()));
}

void Label(cv::Mat& img, const std::string& text, cv::Point at, double scale) {
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(0, 0, 0), 3);
  cv::putText(img, text, at, cv::FONT_HERSHEY_SIMPLEX, scale, cv::Scalar(255, 255, 255), 1);
}

// The STI (time down, distance along the line to the right) with the fitted streak orientation.
cv::Mat StiPicture(const StivLineResult& r) {
  cv::Mat grey;
  if (r.sti.empty()) return grey;
  const double lim = 3 * std::max(r.texture_std, 1e-6);
  r.sti.convertTo(grey, CV_8U, 127.5 / lim, 127.5);
  const int sx = std::max(1, int(std::ceil(400.0 / grey.cols))), sy = std::max(1, int(std::ceil(300.0 / grey.rows)));
  cv::Mat img;
  cv::resize(grey, img, cv::Size(grey.cols * sx, grey.rows * sy), 0, 0, cv::INTER_NEAREST);
  cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  const bool kept = r.status == "kept";
  if (r.orientation.coherence > 0) {
    const cv::Scalar color = kept ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 0, 255);
    const double p = r.orientation.slope_px * sx / sy;  // picture columns per picture row
    const double rows = img.rows - 1;
    for (int k = -8; k <= 8; ++k) {
      const double x0 = img.cols * (0.5 + k / 8.0) - 0.5 * p * rows;
      cv::line(img, cv::Point2d(x0, 0), cv::Point2d(x0 + p * rows, rows), color, 1, cv::LINE_AA);
    }
  }
  Label(img, r.orientation.lags > 0
                 ? fmt::format("line {}: {} m/s, correlation {:.2f} over {} lags, {}", r.line.id, F(r.along_m_s, 3),
                               r.orientation.correlation, r.orientation.lags, r.status)
                 : fmt::format("line {}: {} m/s, coherence {:.2f}, {}", r.line.id, F(r.along_m_s, 3),
                               r.orientation.coherence, r.status),
        cv::Point(8, 20), 0.5);
  Label(img, fmt::format("t: {:.2f} s down, s: {:.2f} m across", r.dt_s * r.sti.rows, r.spacing_m * (r.samples - 1)),
        cv::Point(8, 40), 0.45);
  return img;
}

cv::Mat LinesPicture(const StivResult& res) {
  cv::Mat img = res.first_frame.empty() ? cv::Mat(res.search_mask.size(), CV_8UC3, cv::Scalar(0, 0, 0))
                                        : res.first_frame.clone();
  if (img.channels() == 1) cv::cvtColor(img, img, cv::COLOR_GRAY2BGR);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(res.search_mask.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  cv::drawContours(img, contours, -1, cv::Scalar(255, 255, 0), 2);
  for (const auto& r : res.lines) {
    std::vector<cv::Point> pl;
    for (const auto& p : r.pixels)
      if (p.allFinite()) pl.emplace_back(int(std::lround(p.x())), int(std::lround(p.y())));
    if (pl.size() < 2) continue;
    const bool kept = r.status == "kept";
    const cv::Scalar color = kept ? cv::Scalar(0, 220, 0) : cv::Scalar(0, 0, 255);
    cv::polylines(img, pl, false, color, 2, cv::LINE_AA);
    // Arrow head at the end the texture moves to.
    const cv::Point tip = r.along_m_s >= 0 ? pl.back() : pl.front();
    cv::circle(img, tip, 4, color, cv::FILLED);
    Label(img, fmt::format("{}: {}", r.line.id, kept ? F(r.speed_m_s, 2) : r.status), pl[pl.size() / 2] + cv::Point(6, -6),
          0.5);
  }
  Label(img, fmt::format("STIV: {} lines, {} kept (green; red: rejected, with the reason)", res.report.lines,
                         res.report.kept),
        cv::Point(20, 40), std::max(0.45, img.cols / 1900.0));
  return img;
}

}  // namespace

void WriteStivOutputs(const std::string& dir, const Json& effective_options, const StivResult& res,
                      const std::string& crs, const Json& extra) {
  EnsureDirectory(dir);
  std::vector<std::vector<std::string>> rows;
  Json feats = Json::array();
  Json lines_json = Json::array();
  for (const auto& r : res.lines) {
    const bool estimated = r.orientation.coherence > 0;
    const auto V = [&](double v, int digits) { return estimated ? F(v, digits) : std::string(""); };
    const StivLine& l = r.line;
    rows.push_back({std::to_string(l.id), F(r.center_in_world.x(), 4), F(r.center_in_world.y(), 4),
                    F(r.center_in_world.z(), 4), V(r.velocity_m_s.x(), 5), V(r.velocity_m_s.y(), 5),
                    V(r.speed_m_s, 5), V(r.direction_deg, 2), F(l.station_m, 3), F(l.start_in_world.x(), 4),
                    F(l.start_in_world.y(), 4), F(l.end_in_world.x(), 4), F(l.end_in_world.y(), 4),
                    V(r.along_m_s, 5), V(r.orientation.coherence, 4),
                    r.orientation.concentration > 0 ? F(r.orientation.concentration, 3) : std::string(""),
                    r.orientation.lags > 0 ? F(r.orientation.correlation, 4) : std::string(""),
                    V(r.orientation.angle_deg, 3), F(r.texture_std, 3), F(r.saturated_fraction, 4),
                    F(r.spacing_m, 5), std::to_string(r.samples), std::to_string(r.frames_used), F(r.dt_s, 6),
                    std::to_string(r.orientation.column_factor), std::to_string(r.orientation.row_factor),
                    std::to_string(r.band_lines), std::to_string(r.band_kept),
                    r.band_kept > 1 ? F(r.band_std_m_s, 5) : std::string(""), r.status});
    Json props = {{"line_id", l.id},
                  {"status", r.status},
                  {"x0", l.start_in_world.x()},
                  {"y0", l.start_in_world.y()},
                  {"x1", l.end_in_world.x()},
                  {"y1", l.end_in_world.y()},
                  {"texture_std", r.texture_std},
                  {"saturated_fraction", r.saturated_fraction},
                  {"band_lines", r.band_lines},
                  {"band_kept", r.band_kept}};
    if (std::isfinite(l.station_m)) props["station_m"] = l.station_m;
    if (estimated) {
      props["vx_m_s"] = r.velocity_m_s.x();
      props["vy_m_s"] = r.velocity_m_s.y();
      props["speed_m_s"] = r.speed_m_s;
      props["along_m_s"] = r.along_m_s;
      props["direction_deg"] = r.direction_deg;
      props["coherence"] = r.orientation.coherence;
      if (r.orientation.lags > 0) props["correlation"] = r.orientation.correlation;
    }
    feats.push_back({{"type", "Feature"},
                     {"geometry", {{"type", "Point"}, {"coordinates", {r.center_in_world.x(), r.center_in_world.y(),
                                                                       r.center_in_world.z()}}}},
                     {"properties", props}});
    lines_json.push_back(props);
  }
  WriteCsv(JoinPath(dir, "velocities.csv"),
           {"track_id", "X", "Y", "Z", "vx_m_s", "vy_m_s", "speed_m_s", "direction_deg", "station_m", "x0", "y0", "x1",
            "y1", "along_m_s", "coherence", "concentration", "correlation", "angle_deg", "texture_std", "saturated_fraction",
            "spacing_m", "samples", "frames", "dt_s", "column_factor", "row_factor", "band_lines", "band_kept",
            "band_std_m_s", "status"},
           rows);
  Json fc;
  fc["type"] = "FeatureCollection";
  fc["name"] = "stiv_stations";
  if (!crs.empty()) {
    std::string urn = crs;
    if (crs.rfind("EPSG:", 0) == 0) urn = "urn:ogc:def:crs:EPSG::" + crs.substr(5);
    fc["crs"] = {{"type", "name"}, {"properties", {{"name", urn}}}};
  }
  fc["features"] = feats;
  WriteFileAtomic(JoinPath(dir, "stations.geojson"), fc.dump(1));
  for (const auto& r : res.lines) {
    const cv::Mat pic = StiPicture(r);
    if (!pic.empty()) WritePng(JoinPath(dir, fmt::format("sti_{}.png", r.line.id)), pic);
  }
  WritePng(JoinPath(dir, "lines.png"), LinesPicture(res));
  WritePng(JoinPath(dir, "search_mask.png"), res.search_mask);
  Json summary = res.report.ToJson();
  summary["stations"] = lines_json;
  for (auto it = extra.begin(); it != extra.end(); ++it) summary[it.key()] = it.value();
  WriteJsonFile(JoinPath(dir, "summary.json"), summary);
  WriteEffectiveOptions(dir, "stiv", effective_options);
}

}  // namespace rivermetry
