// Velocity-area integration of discharge over verticals (ISO 748).
//
// Verticals i = 0..n-1 at stations b_i (increasing), depth d_i, depth-averaged velocity v_i.
//  * mid-section:  q_i = v_i d_i w_i with w_i = (b_{i+1} - b_{i-1}) / 2 (b_{-1} = b_0, b_n = b_{n-1}), so the
//                  first and last vertical (the water edges) carry half a panel. Q = sum q_i.
//  * mean-section: panel j between verticals j and j+1: q_j = (v_j + v_{j+1})/2 (d_j + d_{j+1})/2 (b_{j+1} - b_j).
// For a vertical-walled edge the edge vertical has the full depth; for a sloping bank it has depth 0.
#pragma once

#include <string>
#include <vector>

namespace rivermetry::discharge {

enum class IntegrationMethod { kMidSection, kMeanSection };
const char* IntegrationMethodName(IntegrationMethod m);
IntegrationMethod ParseIntegrationMethod(const std::string& name);  // "mid" or "mean"

struct Vertical {
  double station_m = 0;
  double depth_m = 0;
  double mean_velocity_m_s = 0;  // depth-averaged velocity normal to the section
};

struct IntegrationResult {
  double discharge_m3s = 0;
  double area_m2 = 0;
  // Per vertical (mid-section: its panel; mean-section: half of each adjacent panel, so rows sum to the totals).
  std::vector<double> width_m, area_m2_per_vertical, discharge_m3s_per_vertical;
};

// Verticals must be sorted by station; throws ProcessingError otherwise.
IntegrationResult IntegrateMidSection(const std::vector<Vertical>& verticals);
IntegrationResult IntegrateMeanSection(const std::vector<Vertical>& verticals);
IntegrationResult Integrate(const std::vector<Vertical>& verticals, IntegrationMethod method);

// Fast totals only (no per-vertical arrays), for the Monte Carlo loop. Same formulas as above.
double MidSectionDischarge(const double* station_m, const double* depth_m, const double* velocity_m_s, int n);
double MeanSectionDischarge(const double* station_m, const double* depth_m, const double* velocity_m_s, int n);

}  // namespace rivermetry::discharge
