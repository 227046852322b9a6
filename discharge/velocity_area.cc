#include "discharge/velocity_area.h"

#include "core/error.h"

namespace rivermetry::discharge {

const char* IntegrationMethodName(IntegrationMethod m) {
  return m == IntegrationMethod::kMidSection ? "mid-section" : "mean-section";
}

IntegrationMethod ParseIntegrationMethod(const std::string& name) {
  if (name == "mid" || name == "mid-section" || name == "midsection") return IntegrationMethod::kMidSection;
  if (name == "mean" || name == "mean-section" || name == "meansection") return IntegrationMethod::kMeanSection;
  ThrowInput("invalid integration method '{}' (use mid or mean)", name);
}

namespace {
void CheckSorted(const std::vector<Vertical>& v) {
  for (size_t i = 1; i < v.size(); ++i)
    if (v[i].station_m < v[i - 1].station_m)
      ThrowProcessing("verticals are not sorted by station ({} after {})", v[i].station_m, v[i - 1].station_m);
}
}  // namespace

IntegrationResult IntegrateMidSection(const std::vector<Vertical>& v) {
  CheckSorted(v);
  const size_t n = v.size();
  IntegrationResult r;
  r.width_m.assign(n, 0);
  r.area_m2_per_vertical.assign(n, 0);
  r.discharge_m3s_per_vertical.assign(n, 0);
  for (size_t i = 0; i < n; ++i) {
    const double lo = v[i == 0 ? 0 : i - 1].station_m, hi = v[i + 1 < n ? i + 1 : n - 1].station_m;
    r.width_m[i] = 0.5 * (hi - lo);
    r.area_m2_per_vertical[i] = v[i].depth_m * r.width_m[i];
    r.discharge_m3s_per_vertical[i] = v[i].mean_velocity_m_s * r.area_m2_per_vertical[i];
    r.area_m2 += r.area_m2_per_vertical[i];
    r.discharge_m3s += r.discharge_m3s_per_vertical[i];
  }
  return r;
}

IntegrationResult IntegrateMeanSection(const std::vector<Vertical>& v) {
  CheckSorted(v);
  const size_t n = v.size();
  IntegrationResult r;
  r.width_m.assign(n, 0);
  r.area_m2_per_vertical.assign(n, 0);
  r.discharge_m3s_per_vertical.assign(n, 0);
  for (size_t j = 0; j + 1 < n; ++j) {
    const double w = v[j + 1].station_m - v[j].station_m;
    const double a = 0.5 * (v[j].depth_m + v[j + 1].depth_m) * w;
    const double q = 0.5 * (v[j].mean_velocity_m_s + v[j + 1].mean_velocity_m_s) * a;
    for (size_t k : {j, j + 1}) {
      r.width_m[k] += 0.5 * w;
      r.area_m2_per_vertical[k] += 0.5 * a;
      r.discharge_m3s_per_vertical[k] += 0.5 * q;
    }
    r.area_m2 += a;
    r.discharge_m3s += q;
  }
  return r;
}

IntegrationResult Integrate(const std::vector<Vertical>& v, IntegrationMethod m) {
  return m == IntegrationMethod::kMidSection ? IntegrateMidSection(v) : IntegrateMeanSection(v);
}

double MidSectionDischarge(const double* b, const double* d, const double* u, int n) {
  double q = 0;
  for (int i = 0; i < n; ++i) {
    const double lo = b[i == 0 ? 0 : i - 1], hi = b[i + 1 < n ? i + 1 : n - 1];
    q += u[i] * d[i] * 0.5 * (hi - lo);
  }
  return q;
}

double MeanSectionDischarge(const double* b, const double* d, const double* u, int n) {
  double q = 0;
  for (int j = 0; j + 1 < n; ++j) q += 0.25 * (u[j] + u[j + 1]) * (d[j] + d[j + 1]) * (b[j + 1] - b[j]);
  return q;
}

}  // namespace rivermetry::discharge
