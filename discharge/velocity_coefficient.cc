#include "discharge/velocity_coefficient.h"

#include <cmath>

#include "core/error.h"

namespace rivermetry::discharge {

const char* CoefficientModelName(CoefficientModel m) {
  switch (m) {
    case CoefficientModel::kConstant: return "constant";
    case CoefficientModel::kPowerLaw: return "power";
    case CoefficientModel::kLogLaw: return "log";
  }
  return "?";
}

CoefficientModel ParseCoefficientModel(const std::string& name) {
  if (name == "constant") return CoefficientModel::kConstant;
  if (name == "power" || name == "power-law" || name == "power_law") return CoefficientModel::kPowerLaw;
  if (name == "log" || name == "log-law" || name == "log_law") return CoefficientModel::kLogLaw;
  ThrowInput("invalid velocity coefficient model '{}' (use constant, power or log)", name);
}

void CoefficientOptions::Check() const {
  RM_CHECK_OPTION(constant > 0 && constant <= 1.2, "coefficient.constant", constant);
  RM_CHECK_OPTION(power_law_exponent > 0 && power_law_exponent < 1, "coefficient.power_law_exponent",
                  power_law_exponent);
  RM_CHECK_OPTION(roughness_ks_m > 0 && std::isfinite(roughness_ks_m), "coefficient.roughness_ks_m", roughness_ks_m);
  RM_CHECK_OPTION(roughness_z0_m >= 0 && std::isfinite(roughness_z0_m), "coefficient.roughness_z0_m", roughness_z0_m);
  RM_CHECK_OPTION(standard_uncertainty >= 0 && standard_uncertainty < 0.5, "coefficient.standard_uncertainty",
                  standard_uncertainty);
}

double PowerLawCoefficient(double exponent) {
  const double m = 1.0 / exponent;
  return m / (m + 1.0);
}

double LogLawCoefficient(double depth_m, double z0_m) {
  if (!(depth_m > z0_m)) return 0.0;
  const double l = std::log(depth_m / z0_m);
  return 1.0 - (1.0 - z0_m / depth_m) / l;
}

double VelocityCoefficient(const CoefficientOptions& o, double depth_m) {
  switch (o.model) {
    case CoefficientModel::kConstant: return o.constant;
    case CoefficientModel::kPowerLaw: return PowerLawCoefficient(o.power_law_exponent);
    case CoefficientModel::kLogLaw: return LogLawCoefficient(depth_m, o.RoughnessLength());
  }
  return o.constant;
}

}  // namespace rivermetry::discharge
