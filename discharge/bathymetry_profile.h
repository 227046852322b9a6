// Conversion from the bathymetry stage's cross-section Profile (bathymetry/section.h) to the discharge
// stage's SectionProfile. Kept in its own header so that discharge.h does not depend on bathymetry types.
#pragma once

#include "discharge/section_profile.h"

namespace rivermetry {
struct Profile;
}

namespace rivermetry::discharge {

// Copies stations and points. Gaps of the bathymetry profile (no surface, never bridged) are an InputError when
// they lie in the wetted part at `water_level_m` (the discharge there is unknown); gaps on dry ground are
// dropped. The section id is the profile line's name.
SectionProfile FromBathymetryProfile(const Profile& profile, double water_level_m);

}  // namespace rivermetry::discharge
