#include "core/ply.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"
#include "core/file_util.h"

namespace rivermetry {
namespace {
// Colour value -> byte. NaN (a float colour property) would make the cast undefined (found by fuzz_ply): 0.
uint8_t ColorByte(double v) {
  if (!std::isfinite(v)) return 0;
  return static_cast<uint8_t>(std::clamp(std::round(v), 0.0, 255.0));
}

enum class PType { kI8, kU8, kI16, kU16, kI32, kU32, kF32, kF64 };

bool ParseType(const std::string& s, PType* t) {
  static const std::pair<const char*, PType> kMap[] = {
      {"char", PType::kI8},   {"int8", PType::kI8},     {"uchar", PType::kU8},   {"uint8", PType::kU8},
      {"short", PType::kI16}, {"int16", PType::kI16},   {"ushort", PType::kU16}, {"uint16", PType::kU16},
      {"int", PType::kI32},   {"int32", PType::kI32},   {"uint", PType::kU32},   {"uint32", PType::kU32},
      {"float", PType::kF32}, {"float32", PType::kF32}, {"double", PType::kF64}, {"float64", PType::kF64}};
  for (const auto& [n, v] : kMap)
    if (s == n) {
      *t = v;
      return true;
    }
  return false;
}

size_t TypeSize(PType t) {
  switch (t) {
    case PType::kI8: case PType::kU8: return 1;
    case PType::kI16: case PType::kU16: return 2;
    case PType::kI32: case PType::kU32: case PType::kF32: return 4;
    case PType::kF64: return 8;
  }
  return 0;
}

bool IsIntegral(PType t) { return t != PType::kF32 && t != PType::kF64; }

struct Property {
  std::string name;
  PType type = PType::kF32;
  bool is_list = false;
  PType count_type = PType::kU8;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> props;
  // Parsed data: scalar properties as one column each; list properties flattened with offsets.
  std::vector<std::vector<double>> columns;
  std::vector<std::vector<double>> list_values;
  std::vector<std::vector<uint64_t>> list_offsets;  // size count+1 per list property
  int Find(const std::string& n) const {
    for (size_t i = 0; i < props.size(); ++i)
      if (props[i].name == n) return static_cast<int>(i);
    return -1;
  }
};

enum class Format { kAscii, kBinaryLE, kBinaryBE };

struct PlyData {
  Format format = Format::kAscii;
  std::vector<Element> elements;
  const Element* Get(const std::string& n) const {
    for (const auto& e : elements)
      if (e.name == n) return &e;
    return nullptr;
  }
};

// Reads one value of type t from binary data at p (bounds were checked by the caller).
double ReadBinary(const unsigned char* p, PType t, bool swap) {
  unsigned char buf[8];
  const size_t n = TypeSize(t);
  if (swap)
    for (size_t i = 0; i < n; ++i) buf[i] = p[n - 1 - i];
  else
    std::memcpy(buf, p, n);
  switch (t) {
    case PType::kI8: { int8_t v; std::memcpy(&v, buf, 1); return v; }
    case PType::kU8: { uint8_t v; std::memcpy(&v, buf, 1); return v; }
    case PType::kI16: { int16_t v; std::memcpy(&v, buf, 2); return v; }
    case PType::kU16: { uint16_t v; std::memcpy(&v, buf, 2); return v; }
    case PType::kI32: { int32_t v; std::memcpy(&v, buf, 4); return v; }
    case PType::kU32: { uint32_t v; std::memcpy(&v, buf, 4); return v; }
    case PType::kF32: { float v; std::memcpy(&v, buf, 4); return v; }
    case PType::kF64: { double v; std::memcpy(&v, buf, 8); return v; }
  }
  return 0;
}

PlyData Parse(const std::string& bytes, const std::string& name, const PlyReadOptions& opt) {
  opt.Check();
  // ---- header
  size_t pos = 0;
  auto next_line = [&](std::string* line) -> bool {
    if (pos >= bytes.size()) return false;
    size_t e = bytes.find('\n', pos);
    if (e == std::string::npos) e = bytes.size();
    *line = bytes.substr(pos, e - pos);
    if (!line->empty() && line->back() == '\r') line->pop_back();
    pos = std::min(bytes.size(), e + 1);
    return true;
  };
  std::string line;
  if (!next_line(&line) || line != "ply") ThrowInput("{}: not a PLY file (first line is not 'ply')", name);
  PlyData d;
  bool have_format = false, have_end = false;
  int line_no = 1;
  while (pos < bytes.size() && pos < (size_t(1) << 20)) {
    next_line(&line);
    ++line_no;
    std::istringstream in(line);
    std::string kw;
    in >> kw;
    if (kw.empty() || kw == "comment" || kw == "obj_info") continue;
    if (kw == "end_header") { have_end = true; break; }
    if (kw == "format") {
      std::string f, ver;
      in >> f >> ver;
      if (f == "ascii") d.format = Format::kAscii;
      else if (f == "binary_little_endian") d.format = Format::kBinaryLE;
      else if (f == "binary_big_endian") d.format = Format::kBinaryBE;
      else ThrowInput("{}:{}: unknown PLY format '{}'", name, line_no, f);
      have_format = true;
    } else if (kw == "element") {
      Element e;
      std::string count;
      in >> e.name >> count;
      if (e.name.empty() || count.empty()) ThrowInput("{}:{}: malformed element line '{}'", name, line_no, line);
      if (count[0] == '-') ThrowInput("{}:{}: element '{}' has a negative count {}", name, line_no, e.name, count);
      char* end = nullptr;
      errno = 0;
      const unsigned long long c = std::strtoull(count.c_str(), &end, 10);
      if (*end != '\0' || errno == ERANGE) ThrowInput("{}:{}: element '{}' count '{}' is not a number", name, line_no, e.name, count);
      if (c > opt.max_elements)
        ThrowInput("{}:{}: element '{}' claims {} items, more than the limit {}", name, line_no, e.name, c, opt.max_elements);
      e.count = c;
      for (const auto& o : d.elements)
        if (o.name == e.name) ThrowInput("{}:{}: element '{}' declared twice", name, line_no, e.name);
      d.elements.push_back(e);
    } else if (kw == "property") {
      if (d.elements.empty()) ThrowInput("{}:{}: property before any element", name, line_no);
      Property p;
      std::string t;
      in >> t;
      if (t == "list") {
        std::string ct, vt;
        in >> ct >> vt >> p.name;
        p.is_list = true;
        if (!ParseType(ct, &p.count_type) || !IsIntegral(p.count_type))
          ThrowInput("{}:{}: bad list count type '{}'", name, line_no, ct);
        if (!ParseType(vt, &p.type)) ThrowInput("{}:{}: unknown property type '{}'", name, line_no, vt);
      } else {
        in >> p.name;
        if (!ParseType(t, &p.type)) ThrowInput("{}:{}: unknown property type '{}'", name, line_no, t);
      }
      if (p.name.empty()) ThrowInput("{}:{}: property without a name", name, line_no);
      if (d.elements.back().Find(p.name) >= 0)
        ThrowInput("{}:{}: property '{}' declared twice in element '{}'", name, line_no, p.name, d.elements.back().name);
      d.elements.back().props.push_back(p);
    } else {
      ThrowInput("{}:{}: unexpected header line '{}'", name, line_no, line.substr(0, 80));
    }
  }
  if (!have_end) ThrowInput("{}: PLY header has no end_header (truncated or not a PLY file)", name);
  if (!have_format) ThrowInput("{}: PLY header has no format line", name);

  // ---- plausibility of counts against the bytes present, before any allocation
  const uint64_t remaining = bytes.size() - pos;
  long double needed = 0;
  uint64_t total = 0;
  for (const auto& e : d.elements) {
    if (e.props.empty() && e.count > 0) ThrowInput("{}: element '{}' has items but no properties", name, e.name);
    uint64_t per = 0;
    for (const auto& p : e.props) {
      if (d.format == Format::kAscii) per += 2;
      else per += p.is_list ? TypeSize(p.count_type) : TypeSize(p.type);
    }
    needed += static_cast<long double>(per) * e.count;
    total += e.count;
    if (total > opt.max_elements) ThrowInput("{}: {} items in all, more than the limit {}", name, total, opt.max_elements);
  }
  if (needed > remaining + (d.format == Format::kAscii ? 1 : 0))
    ThrowInput("{}: header declares at least {:.0f} bytes of data but only {} follow (truncated file or lying header)",
               name, static_cast<double>(needed), remaining);

  // ---- body
  const bool swap = d.format == Format::kBinaryBE;
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  size_t cur = pos;
  int ascii_line = line_no;
  for (auto& e : d.elements) {
    e.columns.assign(e.props.size(), {});
    e.list_values.assign(e.props.size(), {});
    e.list_offsets.assign(e.props.size(), {});
    for (size_t k = 0; k < e.props.size(); ++k) {
      if (e.props[k].is_list) e.list_offsets[k].reserve(e.count + 1), e.list_offsets[k].push_back(0);
      else e.columns[k].reserve(e.count);
    }
    for (uint64_t i = 0; i < e.count; ++i) {
      if (d.format == Format::kAscii) {
        // one item per line
        if (cur >= bytes.size()) ThrowInput("{}: truncated: element '{}' item {} of {} missing", name, e.name, i, e.count);
        size_t eol = bytes.find('\n', cur);
        if (eol == std::string::npos) eol = bytes.size();
        ++ascii_line;
        const char* p = bytes.data() + cur;
        const char* lend = bytes.data() + eol;
        auto read_num = [&](const Property& pr, PType t) -> double {
          while (p < lend && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
          if (p >= lend)
            ThrowInput("{}:{}: element '{}' item {}: missing value for property '{}'", name, ascii_line, e.name, i, pr.name);
          const char* s = p;
          while (p < lend && *p != ' ' && *p != '\t' && *p != '\r') ++p;
          std::string tok(s, p);
          char* end = nullptr;
          const double v = std::strtod(tok.c_str(), &end);
          if (end == tok.c_str() || *end != '\0')
            ThrowInput("{}:{}: element '{}' item {}: property '{}' value '{}' is not a number", name, ascii_line, e.name,
                       i, pr.name, tok.substr(0, 40));
          if (IsIntegral(t) && std::isfinite(v) && v != std::floor(v))
            ThrowInput("{}:{}: property '{}' value '{}' is not an integer", name, ascii_line, pr.name, tok.substr(0, 40));
          return v;
        };
        for (size_t k = 0; k < e.props.size(); ++k) {
          const Property& pr = e.props[k];
          if (pr.is_list) {
            const double n = read_num(pr, pr.count_type);
            if (!(n >= 0) || n > static_cast<double>(lend - p))
              ThrowInput("{}:{}: element '{}' item {}: list '{}' length {} is impossible", name, ascii_line, e.name, i, pr.name, n);
            for (int64_t j = 0; j < static_cast<int64_t>(n); ++j) e.list_values[k].push_back(read_num(pr, pr.type));
            e.list_offsets[k].push_back(e.list_values[k].size());
          } else {
            e.columns[k].push_back(read_num(pr, pr.type));
          }
        }
        while (p < lend && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
        if (p != lend) ThrowInput("{}:{}: element '{}' item {}: unexpected extra values", name, ascii_line, e.name, i);
        cur = std::min(bytes.size(), eol + 1);
      } else {
        for (size_t k = 0; k < e.props.size(); ++k) {
          const Property& pr = e.props[k];
          auto need = [&](size_t n) {
            if (cur + n > bytes.size())
              ThrowInput("{}: truncated: element '{}' item {} of {} (property '{}') runs past the end of the file", name,
                         e.name, i, e.count, pr.name);
          };
          if (pr.is_list) {
            need(TypeSize(pr.count_type));
            const double n = ReadBinary(data + cur, pr.count_type, swap);
            cur += TypeSize(pr.count_type);
            if (n < 0) ThrowInput("{}: element '{}' item {}: negative list length {}", name, e.name, i, n);
            need(static_cast<size_t>(n) * TypeSize(pr.type));
            for (int64_t j = 0; j < static_cast<int64_t>(n); ++j) {
              e.list_values[k].push_back(ReadBinary(data + cur, pr.type, swap));
              cur += TypeSize(pr.type);
            }
            e.list_offsets[k].push_back(e.list_values[k].size());
          } else {
            need(TypeSize(pr.type));
            e.columns[k].push_back(ReadBinary(data + cur, pr.type, swap));
            cur += TypeSize(pr.type);
          }
        }
      }
    }
  }
  return d;
}

const std::vector<double>* Column(const Element& e, const std::string& n) {
  const int k = e.Find(n);
  if (k < 0 || e.props[k].is_list) return nullptr;
  return &e.columns[k];
}

}  // namespace

void PlyReadOptions::Check() const { RM_CHECK_OPTION(max_elements > 0, "max_elements", max_elements); }

PointCloud ParsePlyPointCloud(const std::string& bytes, const std::string& name, const PlyReadOptions& opt) {
  const PlyData d = Parse(bytes, name, opt);
  const Element* v = d.Get("vertex");
  if (!v) ThrowInput("{}: PLY file has no 'vertex' element", name);
  const auto *x = Column(*v, "x"), *y = Column(*v, "y"), *z = Column(*v, "z");
  if (!x || !y || !z) ThrowInput("{}: vertex element lacks scalar x, y and z properties", name);
  PointCloud c;
  const size_t n = v->count;
  c.xyz.resize(n);
  for (size_t i = 0; i < n; ++i) {
    c.xyz[i] = {(*x)[i], (*y)[i], (*z)[i]};
    if (!opt.allow_nonfinite && !c.xyz[i].allFinite())
      ThrowInput("{}: vertex {} has a non-finite coordinate ({}, {}, {})", name, i, (*x)[i], (*y)[i], (*z)[i]);
  }
  std::vector<std::string> used = {"x", "y", "z"};
  auto col3 = [&](const char* a, const char* b, const char* cc) -> bool {
    return Column(*v, a) && Column(*v, b) && Column(*v, cc);
  };
  const char* rgbn[3] = {"red", "green", "blue"};
  if (!col3("red", "green", "blue") && col3("r", "g", "b")) rgbn[0] = "r", rgbn[1] = "g", rgbn[2] = "b";
  if (!col3(rgbn[0], rgbn[1], rgbn[2]) && col3("diffuse_red", "diffuse_green", "diffuse_blue"))
    rgbn[0] = "diffuse_red", rgbn[1] = "diffuse_green", rgbn[2] = "diffuse_blue";
  if (col3(rgbn[0], rgbn[1], rgbn[2])) {
    const bool is_float = v->props[v->Find(rgbn[0])].type == PType::kF32 || v->props[v->Find(rgbn[0])].type == PType::kF64;
    c.rgb.resize(n);
    for (int k = 0; k < 3; ++k) {
      const auto& col = *Column(*v, rgbn[k]);
      for (size_t i = 0; i < n; ++i) {
        double val = is_float ? col[i] * 255.0 : col[i];
        if (!std::isfinite(val)) val = 0;
        c.rgb[i][k] = ColorByte(val);
      }
      used.push_back(rgbn[k]);
    }
  } else if (Column(*v, "rgb")) {  // PCL's packed rgb (float or uint)
    const int k = v->Find("rgb");
    const auto& col = *Column(*v, "rgb");
    c.rgb.resize(n);
    for (size_t i = 0; i < n; ++i) {
      uint32_t packed;
      if (v->props[k].type == PType::kF32) {
        const float f = static_cast<float>(col[i]);
        std::memcpy(&packed, &f, 4);
      } else {
        packed = static_cast<uint32_t>(col[i]);
      }
      c.rgb[i] = Rgb((packed >> 16) & 255, (packed >> 8) & 255, packed & 255);
    }
    used.push_back("rgb");
  }
  if (col3("nx", "ny", "nz")) {
    c.normals.resize(n);
    for (size_t i = 0; i < n; ++i)
      c.normals[i] = Eigen::Vector3f((*Column(*v, "nx"))[i], (*Column(*v, "ny"))[i], (*Column(*v, "nz"))[i]);
    used.insert(used.end(), {"nx", "ny", "nz"});
  }
  for (const char* cls : {"class", "classification", "scalar_Classification", "scalar_classification"}) {
    if (const auto* col = Column(*v, cls)) {
      c.classification.resize(n);
      for (size_t i = 0; i < n; ++i) {
        const double val = (*col)[i];
        if (!(val >= 0 && val <= 255)) ThrowInput("{}: vertex {} has class {} outside 0..255", name, i, val);
        c.classification[i] = static_cast<uint8_t>(val);
      }
      used.push_back(cls);
      break;
    }
  }
  for (size_t k = 0; k < v->props.size(); ++k) {
    const auto& p = v->props[k];
    if (p.is_list || std::find(used.begin(), used.end(), p.name) != used.end()) continue;
    if (p.name == "alpha") continue;
    c.scalars[p.name] = v->columns[k];
  }
  if (const Element* o = d.Get("observation")) {
    const auto *vi = Column(*o, "vertex_index"), *im = Column(*o, "image_id"), *ox = Column(*o, "x"),
               *oy = Column(*o, "y");
    if (!vi || !im || !ox || !oy)
      ThrowInput("{}: 'observation' element needs vertex_index, image_id, x and y properties", name);
    c.observations.resize(n);
    for (size_t i = 0; i < o->count; ++i) {
      const double idx = (*vi)[i];
      if (!(idx >= 0 && idx < static_cast<double>(n)))
        ThrowInput("{}: observation {} refers to vertex {} but there are {} vertices", name, i, idx, n);
      if (!std::isfinite((*ox)[i]) || !std::isfinite((*oy)[i]))
        ThrowInput("{}: observation {} has a non-finite pixel", name, i);
      c.observations[static_cast<size_t>(idx)].push_back(
          {static_cast<int32_t>((*im)[i]), static_cast<float>((*ox)[i]), static_cast<float>((*oy)[i])});
    }
  }
  return c;
}

TriangleMesh ParsePlyMesh(const std::string& bytes, const std::string& name, const PlyReadOptions& opt) {
  const PlyData d = Parse(bytes, name, opt);
  const Element* v = d.Get("vertex");
  if (!v) ThrowInput("{}: PLY file has no 'vertex' element", name);
  const auto *x = Column(*v, "x"), *y = Column(*v, "y"), *z = Column(*v, "z");
  if (!x || !y || !z) ThrowInput("{}: vertex element lacks scalar x, y and z properties", name);
  TriangleMesh m;
  m.vertices.resize(v->count);
  for (size_t i = 0; i < v->count; ++i) {
    m.vertices[i] = {(*x)[i], (*y)[i], (*z)[i]};
    if (!opt.allow_nonfinite && !m.vertices[i].allFinite())
      ThrowInput("{}: vertex {} has a non-finite coordinate", name, i);
  }
  if (Column(*v, "red") && Column(*v, "green") && Column(*v, "blue")) {
    m.vertex_rgb.resize(v->count);
    for (size_t i = 0; i < v->count; ++i)
      m.vertex_rgb[i] = Rgb(ColorByte((*Column(*v, "red"))[i]), ColorByte((*Column(*v, "green"))[i]),
                            ColorByte((*Column(*v, "blue"))[i]));
  }
  const Element* f = d.Get("face");
  if (!f) ThrowInput("{}: PLY file has no 'face' element (not a mesh)", name);
  int k = f->Find("vertex_indices");
  if (k < 0) k = f->Find("vertex_index");
  if (k < 0 || !f->props[k].is_list) ThrowInput("{}: face element lacks a list property 'vertex_indices'", name);
  const auto& vals = f->list_values[k];
  const auto& off = f->list_offsets[k];
  const double nv = static_cast<double>(v->count);
  for (size_t i = 0; i < f->count; ++i) {
    const uint64_t b = off[i], e = off[i + 1];
    if (e - b < 3) ThrowInput("{}: face {} has {} vertices (need at least 3)", name, i, e - b);
    for (uint64_t j = b; j < e; ++j)
      if (!(vals[j] >= 0 && vals[j] < nv))
        ThrowInput("{}: face {} refers to vertex {} but there are {} vertices", name, i, vals[j], v->count);
    for (uint64_t j = b + 1; j + 1 < e; ++j)  // fan-triangulate polygons
      m.faces.emplace_back(static_cast<int>(vals[b]), static_cast<int>(vals[j]), static_cast<int>(vals[j + 1]));
  }
  return m;
}

PointCloud ReadPlyPointCloud(const std::string& path, const PlyReadOptions& opt) {
  return ParsePlyPointCloud(ReadFileToString(path, uint64_t(64) << 30), path, opt);
}

TriangleMesh ReadPlyMesh(const std::string& path, const PlyReadOptions& opt) {
  return ParsePlyMesh(ReadFileToString(path, uint64_t(64) << 30), path, opt);
}

namespace {

class PlyOut {
 public:
  PlyOut(std::ostream& out, bool binary) : out_(out), binary_(binary) {}
  template <typename T>
  void Put(T v, bool last = false) {
    if (binary_) {
      out_.write(reinterpret_cast<const char*>(&v), sizeof(T));
    } else {
      if constexpr (std::is_same_v<T, uint8_t> || std::is_same_v<T, int8_t>) out_ << static_cast<int>(v);
      else if constexpr (std::is_floating_point_v<T>) out_ << fmt::format("{}", v);  // shortest round-trip
      else out_ << v;
      out_ << (last ? '\n' : ' ');
    }
  }

 private:
  std::ostream& out_;
  bool binary_;
};

}  // namespace

void WritePlyPointCloud(const std::string& path, const PointCloud& c, const PlyWriteOptions& opt) {
  c.CheckConsistent();
  c.CheckFinite(path);
  AtomicFile file(path);
  {
    std::ofstream out(file.temp_path(), std::ios::binary);
    if (!out) ThrowInput("{}: cannot open for writing", path);
    out << "ply\nformat " << (opt.binary ? "binary_little_endian" : "ascii") << " 1.0\n";
    out << "comment written by rivermetry " << RIVERMETRY_VERSION << "\n";
    if (!opt.comment.empty()) out << "comment " << opt.comment << "\n";
    const char* ct = opt.double_coordinates ? "double" : "float";
    out << "element vertex " << c.size() << "\n";
    out << "property " << ct << " x\nproperty " << ct << " y\nproperty " << ct << " z\n";
    if (c.HasRgb()) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    if (c.HasNormals()) out << "property float nx\nproperty float ny\nproperty float nz\n";
    if (c.HasClassification()) out << "property uchar class\n";
    for (const auto& [n, v] : c.scalars) out << "property double " << n << "\n";
    size_t nobs = 0;
    for (const auto& o : c.observations) nobs += o.size();
    if (c.HasObservations())
      out << "element observation " << nobs
          << "\nproperty int vertex_index\nproperty int image_id\nproperty float x\nproperty float y\n";
    out << "end_header\n";
    PlyOut w(out, opt.binary);
    const bool extras = c.HasRgb() || c.HasNormals() || c.HasClassification() || !c.scalars.empty();
    for (size_t i = 0; i < c.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        const bool last = k == 2 && !extras;
        if (opt.double_coordinates) w.Put<double>(c.xyz[i][k], last);
        else w.Put<float>(static_cast<float>(c.xyz[i][k]), last);
      }
      const bool more_n = c.HasClassification() || !c.scalars.empty();
      if (c.HasRgb())
        for (int k = 0; k < 3; ++k) w.Put<uint8_t>(c.rgb[i][k], k == 2 && !c.HasNormals() && !more_n);
      if (c.HasNormals())
        for (int k = 0; k < 3; ++k) w.Put<float>(c.normals[i][k], k == 2 && !more_n);
      if (c.HasClassification()) w.Put<uint8_t>(c.classification[i], c.scalars.empty());
      size_t s = 0;
      for (const auto& [n, v] : c.scalars) w.Put<double>(v[i], ++s == c.scalars.size());
    }
    for (size_t i = 0; i < c.observations.size(); ++i)
      for (const auto& o : c.observations[i]) {
        w.Put<int32_t>(static_cast<int32_t>(i));
        w.Put<int32_t>(o.image_id);
        w.Put<float>(o.x);
        w.Put<float>(o.y, true);
      }
    out.flush();
    if (!out) ThrowProcessing("{}: write failed", path);
  }
  file.Commit();
}

void WritePlyMesh(const std::string& path, const TriangleMesh& m, const PlyWriteOptions& opt) {
  m.Check(path);
  AtomicFile file(path);
  {
    std::ofstream out(file.temp_path(), std::ios::binary);
    if (!out) ThrowInput("{}: cannot open for writing", path);
    out << "ply\nformat " << (opt.binary ? "binary_little_endian" : "ascii") << " 1.0\n";
    out << "comment written by rivermetry " << RIVERMETRY_VERSION << "\n";
    if (!opt.comment.empty()) out << "comment " << opt.comment << "\n";
    const char* ct = opt.double_coordinates ? "double" : "float";
    out << "element vertex " << m.vertices.size() << "\n";
    out << "property " << ct << " x\nproperty " << ct << " y\nproperty " << ct << " z\n";
    const bool rgb = !m.vertex_rgb.empty();
    if (rgb) out << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    out << "element face " << m.faces.size() << "\nproperty list uchar int vertex_indices\nend_header\n";
    PlyOut w(out, opt.binary);
    for (size_t i = 0; i < m.vertices.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        if (opt.double_coordinates) w.Put<double>(m.vertices[i][k], k == 2 && !rgb);
        else w.Put<float>(static_cast<float>(m.vertices[i][k]), k == 2 && !rgb);
      }
      if (rgb)
        for (int k = 0; k < 3; ++k) w.Put<uint8_t>(m.vertex_rgb[i][k], k == 2);
    }
    for (const auto& f : m.faces) {
      w.Put<uint8_t>(3);
      for (int k = 0; k < 3; ++k) w.Put<int32_t>(f[k], k == 2);
    }
    out.flush();
    if (!out) ThrowProcessing("{}: write failed", path);
  }
  file.Commit();
}

}  // namespace rivermetry
