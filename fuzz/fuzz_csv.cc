// CSV tables, GCP files and image-observation files (core csv.h), plus the stage CSV readers built on them
// (GNSS positions, survey points, profiles, tracks, poses, polygons, a gauge's level series, gaugings), and the ISO
// time and file-name time parsers on the text. The first byte selects the reader.
#include <algorithm>
#include <cstdint>
#include <string>

#include "bathymetry/section.h"
#include "core/csv.h"
#include "core/level_series.h"
#include "core/time_util.h"
#include "discharge/rating_stage.h"
#include "discharge/section_profile.h"
#include "discharge/tracks.h"
#include "fuzz/fuzz_util.h"
#include "sfm/georef.h"
#include "velocimetry/ptv_io.h"
#include "velocimetry/search_mask.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace rivermetry;
  if (size == 0) return 0;
  const uint8_t selector = data[0] % 12;
  ++data;
  --size;
  const std::string text(reinterpret_cast<const char*>(data), size);
  // The table parser itself and typed access to every cell.
  fuzz::ExpectInputErrorOnly("CsvTable::Parse", [&] {
    const CsvTable t = CsvTable::Parse(text, "fuzz.csv");
    for (size_t r = 0; r < t.rows() && r < 64; ++r)
      for (int c = 0; c < int(t.header().size()) && c < 16; ++c) {
        fuzz::ExpectInputErrorOnly("CsvTable::Number", [&] { (void)t.Number(r, c); });
        fuzz::ExpectInputErrorOnly("CsvTable::Integer", [&] { (void)t.Integer(r, c); });
        fuzz::ExpectInputErrorOnly("CsvTable::Boolean", [&] { (void)t.Boolean(r, c); });
      }
  });
  (void)ParseIsoTime(text);
  fuzz::ExpectInputErrorOnly("TimeFromPattern", [&] {
    const size_t cut = text.find('\n');
    if (cut != std::string::npos) (void)TimeFromPattern(text.substr(cut + 1, 256), text.substr(0, std::min<size_t>(cut, 64)));
  });
  const std::string path = fuzz::WriteScratch(".csv", data, size);
  switch (selector) {
    case 0: fuzz::ExpectInputErrorOnly("ReadGcps", [&] { ReadGcps(path); }); break;
    case 1: fuzz::ExpectInputErrorOnly("ReadImageObservations", [&] { ReadImageObservations(path); }); break;
    case 2: fuzz::ExpectInputErrorOnly("ReadGnssCsv", [&] { ReadGnssCsv(path); }); break;
    case 3: fuzz::ExpectInputErrorOnly("ReadSurveyPointsCsv", [&] { ReadSurveyPointsCsv(path); }); break;
    case 4: fuzz::ExpectInputErrorOnly("bathymetry ReadProfileCsv", [&] { ReadProfileCsv(path); }); break;
    case 5: fuzz::ExpectInputErrorOnly("discharge ReadProfileCsv", [&] { discharge::ReadProfileCsv(path, ""); }); break;
    case 6: fuzz::ExpectInputErrorOnly("ReadTracksCsv", [&] { discharge::ReadTracksCsv(path); }); break;
    case 7: fuzz::ExpectInputErrorOnly("ReadPosesCsv", [&] { ReadPosesCsv(path); }); break;
    case 8: fuzz::ExpectInputErrorOnly("ReadPolygonCsv", [&] { ReadPolygonCsv(path); }); break;
    case 9: fuzz::ExpectInputErrorOnly("ReadLevelSeries", [&] {
      const LevelSeries l = ReadLevelSeries(path);
      (void)InterpolateLevel(l, l.samples.front().time_unix_s + 1, 3600);
    }); break;
    case 10: fuzz::ExpectInputErrorOnly("ReadGaugingsCsv", [&] { discharge::ReadGaugingsCsv(path); }); break;
    default: fuzz::ExpectInputErrorOnly("ReadGcps", [&] { ReadGcps(path); }); break;
  }
  return 0;
}
