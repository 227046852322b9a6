// The velocity coefficient alpha = (depth-averaged velocity) / (surface velocity) of a vertical.
//
// Models (closed forms, z = height above the bed, h = local depth, u_s = u(h) the surface velocity):
//  * constant:  alpha = c (default 0.85, the common default; typical range 0.84-0.90).
//  * power law: u(z) = u_s (z/h)^(1/m)  =>  alpha = (1/h) int_0^h (z/h)^(1/m) dz = m / (m + 1)
//               (1/m = 1/7: 0.875, 1/6: 0.857). Independent of depth.
//  * log law:   u(z) = (u*/kappa) ln(z/z0) for z > z0 (0 below), z0 = ks/30 (Nikuradse sand roughness ks)
//               =>  alpha = [h ln(h/z0) - h + z0] / [h ln(h/z0)] = 1 - (1 - z0/h) / ln(h/z0)   for h > z0,
//               0 for h <= z0. alpha grows with relative depth h/ks (h/ks = 10: 0.825, 100: 0.875).
#pragma once

#include <string>
#include "core/options.h"

namespace rivermetry::discharge {

enum class CoefficientModel { kConstant, kPowerLaw, kLogLaw };
const char* CoefficientModelName(CoefficientModel m);
CoefficientModel ParseCoefficientModel(const std::string& name);  // "constant", "power", "log"; InputError otherwise

struct CoefficientOptions {
  CoefficientModel model = CoefficientModel::kConstant;  // how alpha is obtained per vertical
  double constant = 0.85;            // alpha for the constant model; must lie in (0, 1.2]
  double power_law_exponent = 1.0 / 7.0;  // 1/m of the power-law profile, in (0, 1)
  double roughness_ks_m = 0.05;      // Nikuradse equivalent sand roughness for the log law (z0 = ks / 30), > 0
  double roughness_z0_m = 0;         // log law: if > 0, the roughness length z0 directly (overrides ks)
  double RoughnessLength() const { return roughness_z0_m > 0 ? roughness_z0_m : roughness_ks_m / 30.0; }
  double standard_uncertainty = 0.03;  // standard uncertainty of alpha (absolute, common to all verticals), >= 0
  void Check() const;
};
// Its fields for the CLI, the project file and options.json (discharge/options.cc).
void DescribeOptions(OptionGroup g, CoefficientOptions& o);

double PowerLawCoefficient(double exponent);               // m / (m + 1) with exponent = 1/m
double LogLawCoefficient(double depth_m, double z0_m);     // see above; 0 when depth <= z0
// alpha of one vertical of the given depth under the options' model.
double VelocityCoefficient(const CoefficientOptions& options, double depth_m);

}  // namespace rivermetry::discharge
