// DEM building, gap filling, sampling, ray intersection and GeoTIFF I/O (GDAL only in this file).
#include "bathymetry/surface.h"
#include "bathymetry/geotiff.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <cpl_conv.h>
#include <cpl_error.h>
#include <gdal_priv.h>
#include <ogr_spatialref.h>

#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"

namespace rivermetry {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr float kNoData = -9999.0f;

double Statistic(double* begin, double* end, DemStatistic s) {
  const size_t n = static_cast<size_t>(end - begin);
  switch (s) {
    case DemStatistic::kMean: return std::accumulate(begin, end, 0.0) / static_cast<double>(n);
    case DemStatistic::kMin: return *std::min_element(begin, end);
    case DemStatistic::kMax: return *std::max_element(begin, end);
    case DemStatistic::kMedian: {
      double* mid = begin + n / 2;
      std::nth_element(begin, mid, end);
      if (n % 2 == 1) return *mid;
      const double upper = *mid;
      const double lower = *std::max_element(begin, mid);
      return 0.5 * (lower + upper);
    }
  }
  return kNaN;
}

// Fills interior holes (4-connected empty components not touching the border) whose bounding box fits
// in max_gap_fill_m, by inverse-distance weighting of the valid cells bordering the hole.
void FillGaps(Dem* dem, double max_gap_fill_m, DemReport* rep) {
  const int W = dem->cols, H = dem->rows;
  std::vector<int> label(static_cast<size_t>(W) * H, -1);
  std::vector<int> stack, comp;
  int next = 0;
  for (int r0 = 0; r0 < H; ++r0) {
    for (int c0 = 0; c0 < W; ++c0) {
      const size_t i0 = dem->Index(c0, r0);
      if (dem->mask[i0] != 0 || label[i0] >= 0) continue;
      comp.clear();
      stack.assign(1, static_cast<int>(i0));
      label[i0] = next;
      bool border = false;
      int cmin = c0, cmax = c0, rmin = r0, rmax = r0;
      while (!stack.empty()) {
        const int i = stack.back();
        stack.pop_back();
        comp.push_back(i);
        const int c = i % W, r = i / W;
        cmin = std::min(cmin, c); cmax = std::max(cmax, c);
        rmin = std::min(rmin, r); rmax = std::max(rmax, r);
        if (c == 0 || r == 0 || c == W - 1 || r == H - 1) border = true;
        const int nb[4][2] = {{c - 1, r}, {c + 1, r}, {c, r - 1}, {c, r + 1}};
        for (const auto& q : nb) {
          if (q[0] < 0 || q[1] < 0 || q[0] >= W || q[1] >= H) continue;
          const size_t j = dem->Index(q[0], q[1]);
          if (dem->mask[j] == 0 && label[j] < 0) {
            label[j] = next;
            stack.push_back(static_cast<int>(j));
          }
        }
      }
      ++next;
      if (border) continue;  // outside the measured area, not a hole
      const double extent_m = std::max(cmax - cmin + 1, rmax - rmin + 1) * dem->cell_size_m;
      if (max_gap_fill_m <= 0 || extent_m > max_gap_fill_m + 1e-9) {
        ++rep->holes_left;
        continue;
      }
      // Valid cells bordering the hole (8-neighbourhood).
      std::vector<int> rim;
      for (int i : comp) {
        const int c = i % W, r = i / W;
        for (int dr = -1; dr <= 1; ++dr)
          for (int dc = -1; dc <= 1; ++dc) {
            const int cc = c + dc, rr = r + dr;
            if (cc < 0 || rr < 0 || cc >= W || rr >= H) continue;
            const size_t j = dem->Index(cc, rr);
            if (dem->mask[j] == static_cast<uint8_t>(DemCell::kMeasured)) rim.push_back(static_cast<int>(j));
          }
      }
      std::sort(rim.begin(), rim.end());
      rim.erase(std::unique(rim.begin(), rim.end()), rim.end());
      if (rim.empty()) { ++rep->holes_left; continue; }
      for (int i : comp) {
        const int c = i % W, r = i / W;
        double sw = 0, sz = 0;
        for (int j : rim) {
          const double dc = (j % W) - c, dr = (j / W) - r;
          const double w = 1.0 / (dc * dc + dr * dr);
          sw += w;
          sz += w * dem->z[j];
        }
        dem->z[i] = sz / sw;
        dem->mask[i] = static_cast<uint8_t>(DemCell::kFilled);
      }
      ++rep->holes_filled;
    }
  }
}

std::string GdalMessage() {
  const char* m = CPLGetLastErrorMsg();
  return (m && *m) ? std::string(m) : std::string("no GDAL message");
}

}  // namespace

DemStatistic ParseDemStatistic(const std::string& name) {
  if (name == "median") return DemStatistic::kMedian;
  if (name == "mean") return DemStatistic::kMean;
  if (name == "min") return DemStatistic::kMin;
  if (name == "max") return DemStatistic::kMax;
  ThrowInput("unknown DEM statistic '{}' (expected median, mean, min or max)", name);
}
const char* ToString(DemStatistic s) {
  switch (s) {
    case DemStatistic::kMedian: return "median";
    case DemStatistic::kMean: return "mean";
    case DemStatistic::kMin: return "min";
    case DemStatistic::kMax: return "max";
  }
  return "?";
}

bool Dem::CellOf(double x, double y, int* c, int* r) const {
  const double fc = (x - x_min) / cell_size_m, fr = (y_max - y) / cell_size_m;
  if (!(fc >= 0) || !(fr >= 0) || fc >= cols || fr >= rows) return false;
  *c = static_cast<int>(fc);
  *r = static_cast<int>(fr);
  return true;
}

double Dem::Sample(double x, double y) const {
  int c, r;
  if (!CellOf(x, y, &c, &r) || !Valid(c, r)) return kNaN;
  const double fc = (x - x_min) / cell_size_m - 0.5, fr = (y_max - y) / cell_size_m - 0.5;
  const int c0 = static_cast<int>(std::floor(fc)), r0 = static_cast<int>(std::floor(fr));
  const double tc = fc - c0, tr = fr - r0;
  double zs[4];
  const int cs[4] = {c0, c0 + 1, c0, c0 + 1}, rs[4] = {r0, r0, r0 + 1, r0 + 1};
  for (int k = 0; k < 4; ++k) {
    const int cc = std::clamp(cs[k], 0, cols - 1), rr = std::clamp(rs[k], 0, rows - 1);
    if (!Valid(cc, rr)) return z[Index(c, r)];  // nearest-cell value next to empty cells
    zs[k] = z[Index(cc, rr)];
  }
  return (1 - tr) * ((1 - tc) * zs[0] + tc * zs[1]) + tr * ((1 - tc) * zs[2] + tc * zs[3]);
}

size_t Dem::CountCells(DemCell kind) const {
  return static_cast<size_t>(std::count(mask.begin(), mask.end(), static_cast<uint8_t>(kind)));
}

void DemOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(cell_size_m) && cell_size_m > 0, "cell_size_m", cell_size_m);
  RM_CHECK_OPTION(min_points_per_cell >= 1, "min_points_per_cell", min_points_per_cell);
  RM_CHECK_OPTION(std::isfinite(max_gap_fill_m) && max_gap_fill_m >= 0, "max_gap_fill_m", max_gap_fill_m);
  RM_CHECK_OPTION(epsg >= 0, "epsg", epsg);
  RM_CHECK_OPTION(max_cells > 0, "max_cells", max_cells);
}

Dem BuildDem(const PointCloud& cloud, const DemOptions& options, DemReport* report) {
  options.Check();
  const Timer timer;
  DemReport rep;
  rep.points_in = cloud.size();
  if (cloud.empty()) ThrowInput("DEM: the point cloud is empty");
  cloud.CheckFinite("DEM input cloud");
  std::vector<bool> use(cloud.size(), true);
  if (cloud.HasClassification() && !options.exclude_classes.empty()) {
    for (size_t i = 0; i < cloud.size(); ++i)
      if (std::find(options.exclude_classes.begin(), options.exclude_classes.end(), cloud.classification[i]) !=
          options.exclude_classes.end()) {
        use[i] = false;
        ++rep.points_excluded_class;
      }
  }
  double xlo = std::numeric_limits<double>::infinity(), xhi = -xlo, ylo = xlo, yhi = -xlo;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!use[i]) continue;
    const auto& p = cloud.xyz[i];
    xlo = std::min(xlo, p.x()); xhi = std::max(xhi, p.x());
    ylo = std::min(ylo, p.y()); yhi = std::max(yhi, p.y());
  }
  if (!(xhi >= xlo)) ThrowInput("DEM: no point left after excluding classes ({} points excluded)", rep.points_excluded_class);
  const double s = options.cell_size_m;
  Dem dem;
  dem.cell_size_m = s;
  dem.epsg = options.epsg;
  dem.x_min = std::floor(xlo / s) * s;
  dem.y_max = std::ceil(yhi / s) * s;
  if (dem.y_max == yhi) dem.y_max += s;  // a point on the north edge would fall outside row 0
  const double fcols = std::floor((xhi - dem.x_min) / s) + 1, frows = std::floor((dem.y_max - ylo) / s) + 1;
  if (fcols * frows > static_cast<double>(options.max_cells))
    ThrowInput("DEM: {} x {} cells of {} m exceed max_cells = {} (extent {:.1f} x {:.1f} m): use a larger cell_size_m",
               fcols, frows, s, options.max_cells, xhi - xlo, yhi - ylo);
  dem.cols = static_cast<int>(fcols);
  dem.rows = static_cast<int>(frows);
  const size_t ncell = static_cast<size_t>(dem.cols) * dem.rows;
  // Counting sort of the elevations by cell.
  std::vector<uint32_t> cell_of(cloud.size(), UINT32_MAX);
  std::vector<size_t> offset(ncell + 1, 0);
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (!use[i]) continue;
    int c, r;
    if (!dem.CellOf(cloud.xyz[i].x(), cloud.xyz[i].y(), &c, &r)) {
      c = std::clamp(static_cast<int>((cloud.xyz[i].x() - dem.x_min) / s), 0, dem.cols - 1);
      r = std::clamp(static_cast<int>((dem.y_max - cloud.xyz[i].y()) / s), 0, dem.rows - 1);
    }
    cell_of[i] = static_cast<uint32_t>(dem.Index(c, r));
    ++offset[cell_of[i] + 1];
    ++rep.points_used;
  }
  for (size_t k = 0; k < ncell; ++k) offset[k + 1] += offset[k];
  std::vector<double> zs(rep.points_used);
  {
    std::vector<size_t> fill(offset.begin(), offset.end() - 1);
    for (size_t i = 0; i < cloud.size(); ++i)
      if (cell_of[i] != UINT32_MAX) zs[fill[cell_of[i]]++] = cloud.xyz[i].z();
  }
  dem.z.assign(ncell, kNaN);
  dem.mask.assign(ncell, static_cast<uint8_t>(DemCell::kEmpty));
  dem.count.assign(ncell, 0);
  for (size_t k = 0; k < ncell; ++k) {
    const size_t n = offset[k + 1] - offset[k];
    dem.count[k] = static_cast<uint32_t>(n);
    if (n < static_cast<size_t>(options.min_points_per_cell) || n == 0) continue;
    dem.z[k] = Statistic(zs.data() + offset[k], zs.data() + offset[k + 1], options.statistic);
    dem.mask[k] = static_cast<uint8_t>(DemCell::kMeasured);
  }
  rep.cells_measured = dem.CountCells(DemCell::kMeasured);
  if (rep.cells_measured == 0)
    ThrowProcessing("DEM: no cell has min_points_per_cell = {} points ({} points over {} cells)",
                    options.min_points_per_cell, rep.points_used, ncell);
  FillGaps(&dem, options.max_gap_fill_m, &rep);
  rep.cells_filled = dem.CountCells(DemCell::kFilled);
  rep.cells_empty = dem.CountCells(DemCell::kEmpty);
  rep.seconds = timer.Seconds();
  if (report) *report = rep;
  return dem;
}

bool IntersectRayDem(const Dem& dem, const Ray& ray, double max_distance_m, Eigen::Vector3d* out) {
  if (dem.cols <= 0 || dem.rows <= 0) return false;
  double zlo = std::numeric_limits<double>::infinity(), zhi = -zlo;
  for (size_t k = 0; k < dem.z.size(); ++k)
    if (dem.mask[k] != 0) { zlo = std::min(zlo, dem.z[k]); zhi = std::max(zhi, dem.z[k]); }
  if (!(zhi >= zlo)) return false;
  // Clip the ray to the DEM's box (slab method) and to [0, max_distance_m].
  const Eigen::Vector3d lo(dem.x_min, dem.y_max - dem.rows * dem.cell_size_m, zlo - 1e-6);
  const Eigen::Vector3d hi(dem.x_min + dem.cols * dem.cell_size_m, dem.y_max, zhi + 1e-6);
  double t0 = 0, t1 = max_distance_m;
  for (int a = 0; a < 3; ++a) {
    const double o = ray.origin[a], d = ray.direction[a];
    if (std::abs(d) < 1e-15) {
      if (o < lo[a] || o > hi[a]) return false;
      continue;
    }
    double ta = (lo[a] - o) / d, tb = (hi[a] - o) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t1 > t0)) return false;
  const double horiz = std::hypot(ray.direction.x(), ray.direction.y());
  const double step = std::min(0.25 * dem.cell_size_m / std::max(horiz, 1e-9), 0.25 * dem.cell_size_m / 1e-3);
  const int64_t n = std::min<int64_t>(static_cast<int64_t>(std::ceil((t1 - t0) / step)) + 1, 10000000);
  auto f = [&](double t) {
    const Eigen::Vector3d p = ray.At(t);
    return p.z() - dem.Sample(p.x(), p.y());
  };
  double ta = t0, fa = f(t0);
  for (int64_t k = 1; k <= n; ++k) {
    const double tb = std::min(t1, t0 + k * (t1 - t0) / n);
    const double fb = f(tb);
    if (std::isfinite(fa) && std::isfinite(fb) && fa >= 0 && fb <= 0) {
      double a = ta, b = tb, va = fa;
      for (int it = 0; it < 60; ++it) {
        const double m = 0.5 * (a + b), vm = f(m);
        if (!std::isfinite(vm)) break;
        if ((vm >= 0) == (va >= 0)) { a = m; va = vm; } else { b = m; }
      }
      const Eigen::Vector3d p = ray.At(0.5 * (a + b));
      *out = Eigen::Vector3d(p.x(), p.y(), dem.Sample(p.x(), p.y()));
      return true;
    }
    ta = tb;
    fa = fb;
  }
  return false;
}

// ---- GeoTIFF -----------------------------------------------------------------------------------------------

GeoRaster RasterGridOf(const Dem& dem) {
  GeoRaster r;
  r.x_min = dem.x_min;
  r.y_max = dem.y_max;
  r.cell_size_m = dem.cell_size_m;
  r.cols = dem.cols;
  r.rows = dem.rows;
  r.epsg = dem.epsg;
  return r;
}

void WriteDemGeoTiff(const std::string& path, const Dem& dem) {
  if (dem.cols <= 0 || dem.rows <= 0 || dem.z.size() != static_cast<size_t>(dem.cols) * dem.rows)
    ThrowInput("{}: DEM to write is empty or inconsistent ({} x {})", path, dem.cols, dem.rows);
  GeoRaster r = RasterGridOf(dem);
  GeoRasterBand z{"elevation_m", std::vector<float>(dem.z.size()), true, kNoData};
  GeoRasterBand m{"mask (0 empty, 1 measured, 2 filled)", std::vector<float>(dem.z.size())};
  for (size_t k = 0; k < dem.z.size(); ++k) {
    z.values[k] = dem.mask[k] != 0 ? static_cast<float>(dem.z[k]) : kNoData;
    m.values[k] = dem.mask[k];
  }
  r.bands = {std::move(z), std::move(m)};
  WriteGeoTiff(path, r);
}

Dem ReadDemGeoTiff(const std::string& path) {
  RequireReadableFile(path);
  GDALAllRegister();
  GDALDataset* ds = static_cast<GDALDataset*>(GDALOpen(path.c_str(), GA_ReadOnly));
  if (!ds) ThrowInput("{}: not a readable raster ({})", path, GdalMessage());
  struct Closer { GDALDataset* d; ~Closer() { GDALClose(d); } } closer{ds};
  double gt[6];
  if (ds->GetGeoTransform(gt) != CE_None) ThrowInput("{}: raster has no geotransform", path);
  if (gt[2] != 0 || gt[4] != 0 || !(gt[1] > 0) || !(gt[5] < 0) || std::abs(gt[1] + gt[5]) > 1e-9 * gt[1])
    ThrowInput("{}: only north-up rasters with square cells are supported (geotransform {}, {}, {}, {}, {}, {})", path,
               gt[0], gt[1], gt[2], gt[3], gt[4], gt[5]);
  Dem dem;
  dem.x_min = gt[0];
  dem.y_max = gt[3];
  dem.cell_size_m = gt[1];
  dem.cols = ds->GetRasterXSize();
  dem.rows = ds->GetRasterYSize();
  if (ds->GetRasterCount() < 1) ThrowInput("{}: raster has no band", path);
  if (static_cast<double>(dem.cols) * dem.rows > double(1 << 28))
    ThrowInput("{}: raster of {} x {} cells is too large", path, dem.cols, dem.rows);
  if (const OGRSpatialReference* srs = ds->GetSpatialRef()) {
    const char* auth = srs->GetAuthorityName(nullptr);
    const char* code = srs->GetAuthorityCode(nullptr);
    if (auth && code && std::string(auth) == "EPSG") dem.epsg = std::atoi(code);
  }
  const size_t n = static_cast<size_t>(dem.cols) * dem.rows;
  dem.z.assign(n, kNaN);
  dem.mask.assign(n, 0);
  GDALRasterBand* b1 = ds->GetRasterBand(1);
  int has_nd = 0;
  const double nd = b1->GetNoDataValue(&has_nd);
  std::vector<double> buf(n);
  if (b1->RasterIO(GF_Read, 0, 0, dem.cols, dem.rows, buf.data(), dem.cols, dem.rows, GDT_Float64, 0, 0) != CE_None)
    ThrowInput("{}: cannot read band 1 ({})", path, GdalMessage());
  std::vector<double> mbuf;
  if (ds->GetRasterCount() >= 2) {
    mbuf.resize(n);
    if (ds->GetRasterBand(2)->RasterIO(GF_Read, 0, 0, dem.cols, dem.rows, mbuf.data(), dem.cols, dem.rows, GDT_Float64,
                                       0, 0) != CE_None)
      ThrowInput("{}: cannot read band 2 ({})", path, GdalMessage());
  }
  for (size_t k = 0; k < n; ++k) {
    const bool valid = std::isfinite(buf[k]) && !(has_nd && buf[k] == nd);
    if (!valid) continue;
    dem.z[k] = buf[k];
    dem.mask[k] = static_cast<uint8_t>(
        (!mbuf.empty() && mbuf[k] == 2) ? DemCell::kFilled : DemCell::kMeasured);
  }
  return dem;
}

void TinOptions::Check() const {
  RM_CHECK_OPTION(std::isfinite(max_edge_cells) && max_edge_cells >= 1.0, "max_edge_cells", max_edge_cells);
  RM_CHECK_OPTION(std::isfinite(max_edge_m) && max_edge_m > 0, "max_edge_m", max_edge_m);
}

}  // namespace rivermetry
