#include "core/time_util.h"

#include <cmath>
#include <cstdint>
#include <cstdio>

#include "core/error.h"

namespace rivermetry {
namespace {

// Days from 1970-01-01 to y-m-d in the proleptic Gregorian calendar (Howard Hinnant's days_from_civil).
int64_t DaysFromCivil(int64_t y, int m, int d) {
  y -= m <= 2;
  const int64_t era = (y >= 0 ? y : y - 399) / 400;
  const int64_t yoe = y - era * 400;
  const int64_t doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const int64_t doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + doe - 719468;
}

bool IsLeap(int y) { return (y % 4 == 0 && y % 100 != 0) || y % 400 == 0; }

int DaysInMonth(int y, int m) {
  static const int kDays[] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return m == 2 && IsLeap(y) ? 29 : kDays[m - 1];
}

bool ValidFields(int y, int mo, int d, int h, int mi, double s) {
  return y >= 1 && y <= 9999 && mo >= 1 && mo <= 12 && d >= 1 && d <= DaysInMonth(y, mo) && h >= 0 && h <= 23 &&
         mi >= 0 && mi <= 59 && s >= 0 && s < 61;  // 60: a leap second, taken as the next second's start
}

double ToUnix(int y, int mo, int d, int h, int mi, double s) {
  return static_cast<double>(DaysFromCivil(y, mo, d)) * 86400.0 + h * 3600.0 + mi * 60.0 + s;
}

// Reads exactly n digits at text[*pos].
bool Digits(const std::string& text, size_t* pos, int n, int* value) {
  if (*pos + n > text.size()) return false;
  int v = 0;
  for (int i = 0; i < n; ++i) {
    const char c = text[*pos + i];
    if (c < '0' || c > '9') return false;
    v = v * 10 + (c - '0');
  }
  *pos += n;
  *value = v;
  return true;
}

bool Expect(const std::string& text, size_t* pos, char c) {
  if (*pos >= text.size() || text[*pos] != c) return false;
  ++*pos;
  return true;
}

}  // namespace

std::optional<double> ParseIsoTime(const std::string& raw) {
  // Trim blanks (CSV cells, YAML scalars).
  size_t b = raw.find_first_not_of(" \t\r\n"), e = raw.find_last_not_of(" \t\r\n");
  if (b == std::string::npos) return std::nullopt;
  const std::string t = raw.substr(b, e - b + 1);
  size_t pos = 0;
  int y, mo, d, h, mi, sec = 0;
  if (!Digits(t, &pos, 4, &y) || !Expect(t, &pos, '-') || !Digits(t, &pos, 2, &mo) || !Expect(t, &pos, '-') ||
      !Digits(t, &pos, 2, &d))
    return std::nullopt;
  if (pos >= t.size() || (t[pos] != 'T' && t[pos] != 't' && t[pos] != ' ')) return std::nullopt;
  ++pos;
  if (!Digits(t, &pos, 2, &h) || !Expect(t, &pos, ':') || !Digits(t, &pos, 2, &mi)) return std::nullopt;
  double frac = 0;
  if (pos < t.size() && t[pos] == ':') {
    ++pos;
    if (!Digits(t, &pos, 2, &sec)) return std::nullopt;
    if (pos < t.size() && (t[pos] == '.' || t[pos] == ',')) {
      ++pos;
      double scale = 0.1;
      const size_t start = pos;
      while (pos < t.size() && t[pos] >= '0' && t[pos] <= '9') {
        frac += scale * (t[pos] - '0');
        scale *= 0.1;
        ++pos;
      }
      if (pos == start) return std::nullopt;
    }
  }
  double offset_s = 0;
  if (pos < t.size()) {
    if (t[pos] == 'Z' || t[pos] == 'z') {
      ++pos;
    } else if (t[pos] == '+' || t[pos] == '-') {
      const int sign = t[pos] == '+' ? 1 : -1;
      ++pos;
      int oh, om = 0;
      if (!Digits(t, &pos, 2, &oh)) return std::nullopt;
      if (pos < t.size() && t[pos] == ':') ++pos;
      if (pos < t.size() && !Digits(t, &pos, 2, &om)) return std::nullopt;
      if (oh > 23 || om > 59) return std::nullopt;
      offset_s = sign * (oh * 3600.0 + om * 60.0);
    } else {
      return std::nullopt;
    }
  }
  if (pos != t.size()) return std::nullopt;
  if (!ValidFields(y, mo, d, h, mi, sec + frac)) return std::nullopt;
  return ToUnix(y, mo, d, h, mi, sec + frac) - offset_s;
}

double ParseIsoTimeOrThrow(const std::string& text, const std::string& what) {
  const auto t = ParseIsoTime(text);
  if (!t) ThrowInput("{}: '{}' is not an ISO 8601 time (e.g. 2026-06-01T12:00:00Z)", what, text);
  return *t;
}

std::string FormatIsoTime(double unix_s) {
  double whole = std::floor(unix_s);
  int ms = static_cast<int>(std::lround((unix_s - whole) * 1000.0));
  if (ms == 1000) {
    whole += 1;
    ms = 0;
  }
  int64_t secs = static_cast<int64_t>(whole);
  int64_t days = secs >= 0 ? secs / 86400 : -((-secs + 86399) / 86400);
  int64_t rem = secs - days * 86400;
  // civil_from_days (Hinnant)
  const int64_t z = days + 719468;
  const int64_t era = (z >= 0 ? z : z - 146096) / 146097;
  const int64_t doe = z - era * 146097;
  const int64_t yoe = (doe - doe / 1460 + doe / 36524 - doe / 146096) / 365;
  int64_t y = yoe + era * 400;
  const int64_t doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
  const int64_t mp = (5 * doy + 2) / 153;
  const int64_t d = doy - (153 * mp + 2) / 5 + 1;
  const int64_t m = mp + (mp < 10 ? 3 : -9);
  y += m <= 2;
  const int h = static_cast<int>(rem / 3600), mi = static_cast<int>(rem % 3600 / 60), s = static_cast<int>(rem % 60);
  if (ms == 0) return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}Z", y, m, d, h, mi, s);
  return fmt::format("{:04d}-{:02d}-{:02d}T{:02d}:{:02d}:{:02d}.{:03d}Z", y, m, d, h, mi, s, ms);
}

namespace {

struct PatternFields {
  int y = 1970, mo = 1, d = 1, doy = 0, h = 0, mi = 0, s = 0;
};

// Backtracking match of pattern[pi..] against text[ti..].
bool MatchFrom(const std::string& text, size_t ti, const std::string& pat, size_t pi, PatternFields* f) {
  while (pi < pat.size()) {
    const char c = pat[pi];
    if (c == '*') {
      for (size_t k = text.size() + 1; k-- > ti;)
        if (MatchFrom(text, k, pat, pi + 1, f)) return true;
      return false;
    }
    if (c == '%') {
      const char conv = pat[pi + 1];
      if (conv == '%') {
        if (!Expect(text, &ti, '%')) return false;
        pi += 2;
        continue;
      }
      int* target = nullptr;
      int n = 2;
      switch (conv) {
        case 'Y': target = &f->y; n = 4; break;
        case 'm': target = &f->mo; break;
        case 'd': target = &f->d; break;
        case 'j': target = &f->doy; n = 3; break;
        case 'H': target = &f->h; break;
        case 'M': target = &f->mi; break;
        case 'S': target = &f->s; break;
        default: return false;  // checked before
      }
      if (!Digits(text, &ti, n, target)) return false;
      pi += 2;
      continue;
    }
    if (!Expect(text, &ti, c)) return false;
    ++pi;
  }
  return ti == text.size();
}

}  // namespace

std::optional<double> TimeFromPattern(const std::string& text, const std::string& pattern) {
  for (size_t i = 0; i < pattern.size(); ++i)
    if (pattern[i] == '%') {
      const char conv = i + 1 < pattern.size() ? pattern[i + 1] : '\0';
      if (std::string("YmdjHMS%").find(conv) == std::string::npos || conv == '\0')
        ThrowInput("time pattern '{}': unsupported conversion '%{}' (supported: %Y %m %d %j %H %M %S %% and *)",
                   pattern, conv == '\0' ? std::string() : std::string(1, conv));
      ++i;
    }
  PatternFields f;
  if (!MatchFrom(text, 0, pattern, 0, &f)) return std::nullopt;
  if (f.doy > 0) {
    if (f.doy > (IsLeap(f.y) ? 366 : 365)) return std::nullopt;
    f.mo = 1;
    f.d = 1;
    if (!ValidFields(f.y, 1, 1, f.h, f.mi, f.s)) return std::nullopt;
    return ToUnix(f.y, 1, 1, f.h, f.mi, f.s) + (f.doy - 1) * 86400.0;
  }
  if (!ValidFields(f.y, f.mo, f.d, f.h, f.mi, f.s)) return std::nullopt;
  return ToUnix(f.y, f.mo, f.d, f.h, f.mi, f.s);
}

}  // namespace rivermetry
