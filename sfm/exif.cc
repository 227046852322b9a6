#include "sfm/exif.h"

#include <cmath>
#include <cstdint>
#include <fstream>

#include "core/error.h"

namespace rivermetry {
namespace {

constexpr size_t kMaxHeadBytes = 256 * 1024;

class Tiff {
 public:
  Tiff(const std::string& data, size_t begin, size_t size, std::string name)
      : d_(data), begin_(begin), size_(size), name_(std::move(name)) {
    if (size_ < 8) Fail("TIFF header too short");
    if (d_[begin_] == 'I' && d_[begin_ + 1] == 'I')
      little_ = true;
    else if (d_[begin_] == 'M' && d_[begin_ + 1] == 'M')
      little_ = false;
    else
      Fail("bad TIFF byte order mark");
    if (U16(2) != 42) Fail("bad TIFF magic");
  }
  uint16_t U16(size_t off) const {
    Need(off, 2);
    const auto* p = reinterpret_cast<const unsigned char*>(d_.data() + begin_ + off);
    return little_ ? uint16_t(p[0] | (p[1] << 8)) : uint16_t((p[0] << 8) | p[1]);
  }
  uint32_t U32(size_t off) const {
    Need(off, 4);
    const auto* p = reinterpret_cast<const unsigned char*>(d_.data() + begin_ + off);
    return little_ ? uint32_t(p[0]) | (uint32_t(p[1]) << 8) | (uint32_t(p[2]) << 16) | (uint32_t(p[3]) << 24)
                   : (uint32_t(p[0]) << 24) | (uint32_t(p[1]) << 16) | (uint32_t(p[2]) << 8) | uint32_t(p[3]);
  }
  uint8_t U8(size_t off) const {
    Need(off, 1);
    return static_cast<uint8_t>(d_[begin_ + off]);
  }
  void Need(size_t off, size_t n) const {
    if (off > size_ || n > size_ - off) Fail("offset " + std::to_string(off) + " out of bounds");
  }
  [[noreturn]] void Fail(const std::string& what) const { ThrowInput("{}: corrupt EXIF: {}", name_, what); }

  struct Entry {
    uint16_t tag, type;
    uint32_t count;
    size_t value_off;  // offset of the value (inline or pointed to)
  };
  // Entries of the IFD at `off`.
  std::vector<Entry> Ifd(size_t off) const {
    const uint16_t n = U16(off);
    if (n > 1000) Fail("IFD with " + std::to_string(n) + " entries");
    std::vector<Entry> out;
    for (uint16_t i = 0; i < n; ++i) {
      const size_t e = off + 2 + 12 * size_t(i);
      Entry en{U16(e), U16(e + 2), U32(e + 4), e + 8};
      const size_t tsize = TypeSize(en.type);
      if (tsize == 0) continue;  // unknown type: skip
      if (en.count > size_) Fail("entry count out of bounds");
      const size_t bytes = tsize * en.count;
      if (bytes > 4) en.value_off = U32(e + 8);
      Need(en.value_off, bytes);
      out.push_back(en);
    }
    return out;
  }
  static size_t TypeSize(uint16_t type) {
    switch (type) {
      case 1: case 2: case 6: case 7: return 1;
      case 3: case 8: return 2;
      case 4: case 9: case 11: return 4;
      case 5: case 10: case 12: return 8;
      default: return 0;
    }
  }
  double Rational(size_t off) const {
    const uint32_t num = U32(off), den = U32(off + 4);
    if (den == 0) Fail("rational with zero denominator");
    return double(num) / double(den);
  }

 private:
  const std::string& d_;
  size_t begin_, size_;
  std::string name_;
  bool little_ = true;
};

}  // namespace

std::optional<ExifGps> ParseExifGps(const std::string& d, const std::string& name) {
  if (d.size() < 4 || static_cast<unsigned char>(d[0]) != 0xFF || static_cast<unsigned char>(d[1]) != 0xD8)
    ThrowInput("{}: not a JPEG file (no SOI marker), cannot read EXIF GPS", name);
  size_t pos = 2;
  while (pos + 4 <= d.size()) {
    if (static_cast<unsigned char>(d[pos]) != 0xFF) return std::nullopt;  // lost sync: no EXIF found
    const unsigned char marker = static_cast<unsigned char>(d[pos + 1]);
    if (marker == 0xD9 || marker == 0xDA) return std::nullopt;  // end of image / start of scan
    if (marker == 0xFF) {
      ++pos;
      continue;
    }
    const size_t len = (size_t(static_cast<unsigned char>(d[pos + 2])) << 8) | static_cast<unsigned char>(d[pos + 3]);
    if (len < 2) ThrowInput("{}: corrupt JPEG segment length {} at byte {}", name, len, pos);
    const size_t seg = pos + 4, seg_size = len - 2;
    if (marker == 0xE1 && seg_size >= 14 && seg + seg_size <= d.size() && d.compare(seg, 6, std::string("Exif\0\0", 6)) == 0) {
      const Tiff t(d, seg + 6, seg_size - 6, name);
      const auto ifd0 = t.Ifd(t.U32(4));
      for (const auto& e : ifd0) {
        if (e.tag != 0x8825) continue;
        const size_t gps_off = e.type == 4 || e.type == 13 ? t.U32(e.value_off) : t.U32(e.value_off);
        char lat_ref = 0, lon_ref = 0;
        double lat = NAN, lon = NAN, alt = 0;
        bool has_alt = false;
        int alt_ref = 0;
        for (const auto& g : t.Ifd(gps_off)) {
          if ((g.tag == 1 || g.tag == 3) && g.type == 2 && g.count >= 1)
            (g.tag == 1 ? lat_ref : lon_ref) = static_cast<char>(t.U8(g.value_off));
          if ((g.tag == 2 || g.tag == 4) && g.type == 5 && g.count >= 3) {
            const double v = t.Rational(g.value_off) + t.Rational(g.value_off + 8) / 60.0 +
                             t.Rational(g.value_off + 16) / 3600.0;
            (g.tag == 2 ? lat : lon) = v;
          }
          if (g.tag == 5 && g.type == 1 && g.count >= 1) alt_ref = t.U8(g.value_off);
          if (g.tag == 6 && g.type == 5 && g.count >= 1) {
            alt = t.Rational(g.value_off);
            has_alt = true;
          }
        }
        if (!std::isfinite(lat) || !std::isfinite(lon)) return std::nullopt;
        if (lat_ref == 'S') lat = -lat;
        if (lon_ref == 'W') lon = -lon;
        if (lat > 90 || lon > 180) ThrowInput("{}: EXIF GPS position ({}, {}) is out of range", name, lat, lon);
        ExifGps out;
        out.position.latitude_deg = lat;
        out.position.longitude_deg = lon;
        out.position.height_m = alt_ref == 1 ? -alt : alt;
        out.has_altitude = has_alt;
        return out;
      }
      return std::nullopt;
    }
    pos = seg + seg_size;
  }
  return std::nullopt;
}

std::optional<ExifGps> ReadExifGps(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) ThrowInput("{}: cannot be read", path);
  std::string head(kMaxHeadBytes, '\0');
  f.read(head.data(), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<size_t>(f.gcount()));
  return ParseExifGps(head, path);
}

}  // namespace rivermetry
