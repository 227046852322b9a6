// Calendar times as rivermetry reads and writes them: ISO 8601 in UTC, held as seconds since the Unix epoch
// (double; sub-second digits kept). Used by the station batch (video times, gauge series) and its outputs.
#pragma once

#include <optional>
#include <string>

namespace rivermetry {

// "2026-06-01T12:00:00Z", "2026-06-01T12:00:00.250+02:00", "2026-06-01 12:00:00" (a space for the T), with
// seconds optional ("2026-06-01T12:00Z"). A time without a zone is UTC (the gauges' and cameras' usual clock is
// written with Z or an offset; say so when it is local time). Returns nullopt for anything else, or for fields out
// of range (month 13, hour 24 ...).
std::optional<double> ParseIsoTime(const std::string& text);
// The same, throwing InputError "<what>: '<text>' is not an ISO 8601 time (e.g. 2026-06-01T12:00:00Z)".
double ParseIsoTimeOrThrow(const std::string& text, const std::string& what);
// "2026-06-01T12:00:00Z", or with milliseconds ("...:00.250Z") when the time has a fraction.
std::string FormatIsoTime(double unix_s);

// A time read from a text (e.g. a file stem) by a strftime-style pattern: %Y %m %d %H %M %S and %j (day of the year)
// as numbers of exactly 4/2/2/2/2/2/3 digits, %% for '%', every other character literal; '*' in the pattern matches
// any run of characters (a camera prefix). The whole text must match. Fields absent from the pattern are 0 (time)
// or 1 (date). UTC. nullopt when the text does not match or a field is out of range; InputError for a pattern with
// another conversion (naming it).
std::optional<double> TimeFromPattern(const std::string& text, const std::string& pattern);

}  // namespace rivermetry
