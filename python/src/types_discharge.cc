// The discharge result (discharge::DischargeReport), read-only, with its stations as numpy views (strided over
// the C++ StationResult records, no copy). rivermetry.discharge(...) returns it by value.
#include <cstddef>

#include "discharge/discharge.h"
#include "discharge/section_profile.h"
#include "python/src/types_util.h"

namespace rivermetry::python {
namespace {

using discharge::DischargeReport;
using discharge::StationResult;

template <typename T, typename M>
py::array StationView(const py::object& self, M StationResult::*member, size_t cols = 0) {
  const auto& r = self.cast<const DischargeReport&>();
  const T* base = r.stations.empty() ? nullptr : reinterpret_cast<const T*>(&(r.stations[0].*member));
  return View(base, r.stations.size(), cols, sizeof(StationResult), self, false);
}

py::dict Stations(const py::object& self) {
  const auto& r = self.cast<const DischargeReport&>();
  py::dict d;
#define RM_DOUBLE(name) d[#name] = StationView<double>(self, &StationResult::name)
  RM_DOUBLE(station_m);
  d["point_in_world"] = StationView<double>(self, &StationResult::point_in_world, 2);
  RM_DOUBLE(bed_elevation_m);
  RM_DOUBLE(depth_m);
  RM_DOUBLE(width_m);
  RM_DOUBLE(area_m2);
  d["track_count"] = StationView<int>(self, &StationResult::track_count);
  RM_DOUBLE(measured_surface_velocity_m_s);
  RM_DOUBLE(spread_mad_m_s);
  RM_DOUBLE(spread_std_m_s);
  RM_DOUBLE(velocity_uncertainty_m_s);
  RM_DOUBLE(surface_velocity_m_s);
  RM_DOUBLE(coefficient);
  RM_DOUBLE(mean_velocity_m_s);
  RM_DOUBLE(discharge_m3s);
  RM_DOUBLE(discharge_share);
#undef RM_DOUBLE
  d["is_edge"] = StationView<bool>(self, &StationResult::is_edge);
  py::array_t<bool> measured(py::ssize_t(r.stations.size()));
  py::list flags;
  for (size_t i = 0; i < r.stations.size(); ++i) {
    measured.mutable_at(i) = r.stations[i].flag == discharge::StationFlag::kMeasured;
    flags.append(discharge::StationFlagName(r.stations[i].flag));
  }
  d["measured"] = measured;
  d["flag"] = flags;
  return d;
}

}  // namespace

void BindDischargeTypes(py::module_& m) {
  py::class_<discharge::UncertaintyResult>(m, "DischargeUncertainty",
                                           "Monte Carlo uncertainty of the discharge (m^3/s): standard uncertainty, "
                                           "95 % interval, and each source's share (one source at a time).")
      .def_readonly("draws", &discharge::UncertaintyResult::draws, "Monte Carlo draws")
      .def_readonly("mean_m3s", &discharge::UncertaintyResult::mean_m3s, "mean of the Monte Carlo draws (m^3/s)")
      .def_readonly("std_m3s", &discharge::UncertaintyResult::std_m3s, "standard uncertainty u(Q) (m^3/s)")
      .def_readonly("p025_m3s", &discharge::UncertaintyResult::p025_m3s, "2.5 % quantile (m^3/s)")
      .def_readonly("p975_m3s", &discharge::UncertaintyResult::p975_m3s, "97.5 % quantile (m^3/s)")
      .def_readonly("expanded_k2_m3s", &discharge::UncertaintyResult::expanded_k2_m3s, "U = 2 u (m^3/s)")
      .def_readonly("std_water_level_m3s", &discharge::UncertaintyResult::std_water_level_m3s, "standard uncertainty from the water level alone (m^3/s)")
      .def_readonly("std_velocity_m3s", &discharge::UncertaintyResult::std_velocity_m3s, "standard uncertainty from the velocities alone (m^3/s)")
      .def_readonly("std_coefficient_m3s", &discharge::UncertaintyResult::std_coefficient_m3s, "standard uncertainty from the velocity coefficient alone (m^3/s)")
      .def_readonly("std_bed_m3s", &discharge::UncertaintyResult::std_bed_m3s, "standard uncertainty from the bed alone (m^3/s)")
      .def("__repr__", [](const discharge::UncertaintyResult& u) {
        return fmt::format("DischargeUncertainty(std_m3s={:.6g}, interval_95_m3s=[{:.6g}, {:.6g}], draws={})", u.std_m3s,
                           u.p025_m3s, u.p975_m3s, u.draws);
      });

  py::class_<DischargeReport>(
      m, "DischargeReport",
      "One section's discharge by the velocity-area method (ISO 748), read-only: Q (m^3/s), the integration method, "
      "the Monte Carlo uncertainty, warnings and the stations (verticals). World frame: the project CRS (E, N, m); "
      "stations measured along the section line (m); velocities normal to the section (m/s). to_dict() is the "
      "discharge.json the CLI writes.")
      .def_readonly("section_id", &DischargeReport::section_id, "the section's id")
      .def_readonly("discharge_m3s", &DischargeReport::discharge_m3s, "Q of the primary method (m^3/s)")
      .def_property_readonly("method", [](const DischargeReport& r) { return discharge::IntegrationMethodName(r.method); },
                             "primary integration method: 'mid-section' or 'mean-section'")
      .def_readonly("discharge_mid_section_m3s", &DischargeReport::discharge_mid_section_m3s, "discharge by the mid-section method (m^3/s)")
      .def_readonly("discharge_mean_section_m3s", &DischargeReport::discharge_mean_section_m3s, "discharge by the mean-section method (m^3/s)")
      .def_readonly("uncertainty", &DischargeReport::uncertainty, "DischargeUncertainty (m^3/s)")
      .def_property_readonly("water_level_m", [](const DischargeReport& r) { return r.water_level.level_m; }, "m")
      .def_property_readonly("water_level_std_m", [](const DischargeReport& r) { return r.water_level.std_m; }, "m")
      .def_property_readonly(
          "normal_in_world", [](const DischargeReport& r) { return py::array_t<double>(2, r.normal_in_world.data()); },
          "unit positive flow direction (E, N) used")
      .def_readonly("normal_flipped", &DischargeReport::normal_flipped, "whether the section normal was flipped to point downstream")
      .def_readonly("left_edge_station_m", &DischargeReport::left_edge_station_m, "station of the left water edge (m)")
      .def_readonly("right_edge_station_m", &DischargeReport::right_edge_station_m, "station of the right water edge (m)")
      .def_readonly("top_width_m", &DischargeReport::top_width_m, "wetted width (m)")
      .def_readonly("wetted_intervals", &DischargeReport::wetted_intervals, "wetted station intervals [(from_m, to_m), ...]")
      .def_readonly("tracks_total", &DischargeReport::tracks_total, "tracks read")
      .def_readonly("tracks_near_section", &DischargeReport::tracks_near_section, "tracks within the search distance of the section")
      .def_readonly("tracks_used", &DischargeReport::tracks_used, "tracks used at stations")
      .def_readonly("area_m2", &DischargeReport::area_m2, "wetted area of the verticals (m^2)")
      .def_readonly("mean_velocity_m_s", &DischargeReport::mean_velocity_m_s, "Q / A (m/s)")
      .def_readonly("mean_surface_velocity_m_s", &DischargeReport::mean_surface_velocity_m_s, "m/s")
      .def_readonly("measured_share", &DischargeReport::measured_share, "share of Q at measured stations (0..1)")
      .def_readonly("measured_stations", &DischargeReport::measured_stations, "stations with a measured velocity")
      .def_readonly("filled_stations", &DischargeReport::filled_stations, "stations whose velocity was filled (no track)")
      .def_readonly("coefficient_model", &DischargeReport::coefficient_model, "velocity coefficient model (constant, log-law, ...)")
      .def_readonly("warnings", &DischargeReport::warnings, "warnings (list of str)")
      .def_property_readonly(
          "sensitivity",
          [](const DischargeReport& r) {
            py::list l;
            for (const auto& s : r.sensitivity) {
              py::dict d;
              d["delta_level_m"] = s.delta_level_m, d["discharge_m3s"] = s.discharge_m3s;
              d["relative_change"] = s.relative_change;
              l.append(d);
            }
            return l;
          },
          "Q at water level offsets: list of {delta_level_m, discharge_m3s, relative_change}")
      .def("__len__", [](const DischargeReport& r) { return r.stations.size(); })
      .def_property_readonly(
          "stations", &Stations,
          "dict of per-station arrays (read-only views over the report, no copy; one entry per vertical, left to right): "
          "station_m, point_in_world (N x 2, E, N in m), bed_elevation_m, depth_m, width_m, area_m2, track_count, "
          "measured_surface_velocity_m_s, spread_mad_m_s, spread_std_m_s, velocity_uncertainty_m_s, "
          "surface_velocity_m_s (used: measured or filled), coefficient (alpha), mean_velocity_m_s, discharge_m3s, "
          "discharge_share, is_edge; measured (bool) and flag (list of str: measured, depth-law, ...) are copies.")
      .def("to_dict", [](const DischargeReport& r) { return JsonToPython(r.ToJson()); },
           "The report as the dict the CLI writes to discharge.json (DischargeReport::ToJson).")
      .def("__repr__", [](const DischargeReport& r) {
        return fmt::format("DischargeReport(section_id='{}', discharge_m3s={:.6g}, u={:.3g} m3/s, method='{}', {} stations, "
                           "measured_share={:.3f}, {} warning(s))",
                           r.section_id, r.discharge_m3s, r.uncertainty.std_m3s, discharge::IntegrationMethodName(r.method),
                           r.stations.size(), r.measured_share, r.warnings.size());
      });

  // For the binding tests (and scripts that already hold the tables): the computation of the discharge stage
  // without its files. rivermetry.discharge(...) is the stage with every option.
  m.def(
      "_compute_discharge",
      [](const py::object& profile_csv, const py::object& tracks_csv, double water_level_m, double water_level_std_m,
         int monte_carlo_draws) {
        const auto profile = discharge::ReadProfileCsv(PathArg(profile_csv));
        const auto tracks = discharge::ReadTracksCsv(PathArg(tracks_csv));
        discharge::DischargeOptions o;
        o.monte_carlo_draws = monte_carlo_draws;
        o.Check();
        return discharge::ComputeDischarge(profile, tracks, {water_level_m, water_level_std_m}, o);
      },
      py::arg("profile_csv"), py::arg("tracks_csv"), py::arg("water_level_m"), py::arg("water_level_std_m"),
      py::arg("monte_carlo_draws") = 2000,
      "Internal: ComputeDischarge with the default options on a profile CSV and a tracks CSV (m, m/s).");
}

}  // namespace rivermetry::python
