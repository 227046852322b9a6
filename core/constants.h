// Mathematical constants shared by every module: the one π of the project and its degree conversions. Use
// these, not M_PI (POSIX, not ISO C++) or a local literal.
#pragma once

namespace rivermetry {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;

}  // namespace rivermetry
