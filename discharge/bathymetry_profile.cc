#include "discharge/bathymetry_profile.h"

#include <cmath>

#include "bathymetry/section.h"
#include "core/error.h"

namespace rivermetry::discharge {

SectionProfile FromBathymetryProfile(const Profile& profile, double water_level_m) {
  const std::string name = profile.line.name.empty() ? std::string("bathymetry profile")
                                                     : "bathymetry profile '" + profile.line.name + "'";
  profile.Check(name);
  for (const ProfileGap& g : profile.gaps) {
    // Is the bed below the water on either side of the gap? Then the gap is in the wetted part.
    const double za = profile.ElevationAt(g.from_station_m), zb = profile.ElevationAt(g.to_station_m);
    if ((std::isfinite(za) && za < water_level_m) || (std::isfinite(zb) && zb < water_level_m))
      ThrowInput("{}: the gap from station {:.2f} to {:.2f} m lies in the wetted part at water level {:.3f} m: "
                 "discharge over a gap is unknown (fill the surface or choose another section)",
                 name, g.from_station_m, g.to_station_m, water_level_m);
  }
  return SectionProfile::FromPoints(profile.line.name, profile.points, name);
}

}  // namespace rivermetry::discharge
