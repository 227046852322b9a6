#include "sfm/evaluate.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include <opencv2/imgcodecs.hpp>

#include "core/config.h"
#include "core/constants.h"
#include "core/error.h"
#include "core/file_util.h"

namespace rivermetry {

double AsciiGrid::Sample(double x, double y) const {
  const double fx = (x - x0) / cell, fy = (y - y0) / cell;
  const int c = static_cast<int>(std::floor(fx)), r = static_cast<int>(std::floor(fy));
  if (c < 0 || r < 0 || c + 1 >= ncols || r + 1 >= nrows) return std::nan("");
  const double u = fx - c, v = fy - r;
  return (1 - u) * (1 - v) * At(c, r) + u * (1 - v) * At(c + 1, r) + (1 - u) * v * At(c, r + 1) +
         u * v * At(c + 1, r + 1);
}

AsciiGrid ReadAsciiGrid(const std::string& path) {
  const std::string text = ReadFileToString(path, uint64_t(2) << 30);
  std::istringstream in(text);
  AsciiGrid g;
  double nodata = -9999;
  bool center_x = false, center_y = false, have_nodata = false;
  std::string key;
  for (int k = 0; k < 6; ++k) {
    const std::streampos pos = in.tellg();
    if (!(in >> key)) ThrowInput("{}: truncated ASCII grid header", path);
    std::string lower = key;
    for (auto& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
    std::string val;
    if (!(in >> val)) ThrowInput("{}: header key '{}' without a value", path, key);
    if (lower == "ncols") g.ncols = static_cast<int>(ParseInt(val, path + ": ncols"));
    else if (lower == "nrows") g.nrows = static_cast<int>(ParseInt(val, path + ": nrows"));
    else if (lower == "xllcorner" || lower == "xllcenter") { g.x0 = ParseDouble(val, path + ": " + key); center_x = lower == "xllcenter"; }
    else if (lower == "yllcorner" || lower == "yllcenter") { g.y0 = ParseDouble(val, path + ": " + key); center_y = lower == "yllcenter"; }
    else if (lower == "cellsize") g.cell = ParseDouble(val, path + ": cellsize");
    else if (lower == "nodata_value") { nodata = ParseDouble(val, path + ": NODATA_value"); have_nodata = true; }
    else { in.seekg(pos); break; }
  }
  (void)have_nodata;
  if (g.ncols <= 0 || g.nrows <= 0 || !(g.cell > 0))
    ThrowInput("{}: invalid ASCII grid header (ncols {}, nrows {}, cellsize {})", path, g.ncols, g.nrows, g.cell);
  const uint64_t n = uint64_t(g.ncols) * uint64_t(g.nrows);
  if (n > text.size() / 2) ThrowInput("{}: header claims {} values but the file has only {} bytes", path, n, text.size());
  if (!center_x) g.x0 += 0.5 * g.cell;
  if (!center_y) g.y0 += 0.5 * g.cell;
  g.values.assign(n, std::nan(""));
  for (int r = g.nrows - 1; r >= 0; --r)
    for (int c = 0; c < g.ncols; ++c) {
      std::string tok;
      if (!(in >> tok)) ThrowInput("{}: truncated: expected {} values", path, n);
      const double v = ParseDouble(tok, path + ": grid value");
      g.values[static_cast<size_t>(r) * g.ncols + c] = v == nodata ? std::nan("") : v;
    }
  return g;
}

void DenseEvaluationOptions::Check() const {
  RM_CHECK_OPTION(coverage_cell_m > 0, "coverage_cell_m", coverage_cell_m);
  RM_CHECK_OPTION(margin_px >= 0, "margin_px", margin_px);
}

DenseEvaluation EvaluateDenseAgainstGrid(const PointCloud& cloud, const AsciiGrid& ref, const CameraNetwork& net,
                                         const DenseEvaluationOptions& o) {
  o.Check();
  DenseEvaluation ev;
  std::vector<double> adz;
  double sum = 0, sum2 = 0;
  std::set<std::pair<int64_t, int64_t>> occupied;
  auto cell_of = [&](double x, double y) {
    return std::make_pair(static_cast<int64_t>(std::floor(x / o.coverage_cell_m)),
                          static_cast<int64_t>(std::floor(y / o.coverage_cell_m)));
  };
  for (const auto& p : cloud.xyz) {
    const double z = ref.Sample(p.x(), p.y());
    if (!std::isfinite(z) || z <= o.dry_above_m) continue;
    const double dz = p.z() - z;
    adz.push_back(std::fabs(dz));
    sum += dz;
    sum2 += dz * dz;
    occupied.insert(cell_of(p.x(), p.y()));
  }
  ev.points_evaluated = adz.size();
  if (!adz.empty()) {
    std::sort(adz.begin(), adz.end());
    ev.median_abs_dz_m = adz[adz.size() / 2];
    ev.p90_abs_dz_m = adz[static_cast<size_t>(0.9 * (adz.size() - 1))];
    ev.mean_dz_m = sum / adz.size();
    ev.rmse_dz_m = std::sqrt(sum2 / adz.size());
  }
  // Coverage cells over the reference extent.
  const double xmin = ref.x0, ymin = ref.y0, xmax = ref.x0 + (ref.ncols - 1) * ref.cell,
               ymax = ref.y0 + (ref.nrows - 1) * ref.cell;
  const int64_t i0 = static_cast<int64_t>(std::floor(xmin / o.coverage_cell_m)),
                j0 = static_cast<int64_t>(std::floor(ymin / o.coverage_cell_m));
  const int64_t ni = static_cast<int64_t>(std::ceil(xmax / o.coverage_cell_m)) - i0 + 1,
                nj = static_cast<int64_t>(std::ceil(ymax / o.coverage_cell_m)) - j0 + 1;
  std::vector<char> nadir;  // optical axis within 20 degrees of straight down
  for (const auto& im : net.images) {
    const Eigen::Vector3d axis = im.cam_from_world.rotation.inverse() * Eigen::Vector3d::UnitZ();
    nadir.push_back(-axis.z() > std::cos(20.0 * kPi / 180.0));
  }
  cv::Mat map;
  if (!o.coverage_png.empty()) {
    if (ni * nj > 64LL * 1024 * 1024) ThrowInput("coverage map of {} x {} cells is too large", ni, nj);
    map = cv::Mat(int(nj), int(ni), CV_8UC3, cv::Scalar(0, 0, 0));
  }
  for (int64_t i = i0; (i + 0.5) * o.coverage_cell_m < xmax; ++i)
    for (int64_t j = j0; (j + 0.5) * o.coverage_cell_m < ymax; ++j) {
      const double x = (i + 0.5) * o.coverage_cell_m, y = (j + 0.5) * o.coverage_cell_m;
      const double z = ref.Sample(x, y);
      if (!std::isfinite(z) || z <= o.dry_above_m) continue;
      int seen = 0, seen_nadir = 0;
      for (size_t k = 0; k < net.images.size(); ++k) {
        const auto& im = net.images[k];
        const Eigen::Vector3d pc = im.cam_from_world.Apply(Eigen::Vector3d(x, y, z));
        if (pc.z() <= 0) continue;
        const Eigen::Vector2d px = im.camera.Project(pc);
        if (!px.allFinite() || !im.camera.IsInImage(px, o.margin_px)) continue;
        ++seen;
        seen_nadir += nadir[k];
        if (seen_nadir >= 2) break;
      }
      const bool covered = seen >= 2 && occupied.count({i, j});
      if (seen_nadir >= 2) {
        ++ev.dry_cells_seen_twice_nadir;
        ev.dry_cells_covered_nadir += covered;
      }
      if (!map.empty())
        map.at<cv::Vec3b>(int(nj - 1 - (j - j0)), int(i - i0)) =
            seen < 2 ? cv::Vec3b(60, 60, 60) : covered ? cv::Vec3b(60, 200, 60) : cv::Vec3b(40, 40, 230);
      if (seen < 2) continue;
      ++ev.dry_cells_seen_twice;
      ev.dry_cells_covered += covered;
    }
  if (!map.empty()) {
    std::vector<uchar> buf;
    if (!cv::imencode(".png", map, buf)) ThrowProcessing("{}: PNG encoding failed", o.coverage_png);
    WriteFileAtomic(o.coverage_png, std::string(buf.begin(), buf.end()));
  }
  ev.coverage = ev.dry_cells_seen_twice ? double(ev.dry_cells_covered) / ev.dry_cells_seen_twice : 0.0;
  ev.coverage_nadir =
      ev.dry_cells_seen_twice_nadir ? double(ev.dry_cells_covered_nadir) / ev.dry_cells_seen_twice_nadir : 0.0;
  return ev;
}

}  // namespace rivermetry
