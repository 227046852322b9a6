#include "sfm/colmap_model.h"

#include <cmath>
#include <cstring>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "core/config.h"
#include "core/error.h"
#include "core/file_util.h"

namespace rivermetry {
namespace {

struct ModelInfo {
  const char* name;
  int id;
  int num_params;
};
constexpr ModelInfo kModels[] = {
    {"SIMPLE_PINHOLE", 0, 3}, {"PINHOLE", 1, 4},          {"SIMPLE_RADIAL", 2, 4},
    {"RADIAL", 3, 5},         {"OPENCV", 4, 8},           {"OPENCV_FISHEYE", 5, 8},
    {"FULL_OPENCV", 6, 12},   {"FOV", 7, 5},              {"SIMPLE_RADIAL_FISHEYE", 8, 4},
    {"RADIAL_FISHEYE", 9, 5}, {"THIN_PRISM_FISHEYE", 10, 12}};

constexpr uint64_t kMaxModelFileBytes = uint64_t(8) << 30;

bool Finite(double v) { return std::isfinite(v); }

// ---------------------------------------------------------------- binary cursor with bounds checks
class Cursor {
 public:
  Cursor(const std::string& bytes, std::string name) : data_(bytes), name_(std::move(name)) {}
  size_t remaining() const { return data_.size() - pos_; }
  size_t pos() const { return pos_; }
  template <typename T>
  T Read(const char* field) {
    if (remaining() < sizeof(T))
      ThrowInput("{}: truncated at byte {} reading {} ({} bytes left, need {})", name_, pos_, field, remaining(),
                 sizeof(T));
    T v;
    std::memcpy(&v, data_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
    return v;
  }
  double ReadFinite(const char* field, const std::string& record) {
    const double v = Read<double>(field);
    if (!Finite(v)) ThrowInput("{}: {} has non-finite {} = {}", name_, record, field, v);
    return v;
  }
  // A count of items that need at least `min_item_bytes` each: checked against the bytes left.
  uint64_t ReadCount(const char* field, size_t min_item_bytes) {
    const uint64_t n = Read<uint64_t>(field);
    if (min_item_bytes > 0 && n > remaining() / min_item_bytes)
      ThrowInput("{}: {} = {} needs at least {} bytes but only {} are left (corrupt or truncated file)", name_, field,
                 n, static_cast<double>(n) * min_item_bytes, remaining());
    return n;
  }
  std::string ReadString(const char* field) {
    const void* end = std::memchr(data_.data() + pos_, '\0', remaining());
    if (!end) ThrowInput("{}: unterminated {} at byte {}", name_, field, pos_);
    const size_t len = static_cast<const char*>(end) - (data_.data() + pos_);
    std::string s(data_.data() + pos_, len);
    pos_ += len + 1;
    return s;
  }
  void ExpectEnd() const {
    if (remaining() != 0) ThrowInput("{}: {} unexpected trailing bytes after the last record", name_, remaining());
  }
  const std::string& name() const { return name_; }

 private:
  const std::string& data_;
  std::string name_;
  size_t pos_ = 0;
};

template <typename T>
void Append(std::string* out, T v) {
  char buf[sizeof(T)];
  std::memcpy(buf, &v, sizeof(T));
  out->append(buf, sizeof(T));
}

// ---------------------------------------------------------------- text helpers
bool IsBlankOrComment(const std::string& line) {
  for (char c : line) {
    if (c == '#') return true;
    if (!std::isspace(static_cast<unsigned char>(c))) return false;
  }
  return true;
}

std::vector<std::string> Tokens(const std::string& line) {
  std::vector<std::string> t;
  std::istringstream in(line);
  std::string s;
  while (in >> s) t.push_back(s);
  return t;
}

double Num(const std::string& tok, const std::string& where, const char* field) {
  try {
    return ParseDouble(tok, field);
  } catch (const InputError&) {
    ThrowInput("{}: field {} value '{}' is not a finite number", where, field, tok);
  }
}

int64_t Int(const std::string& tok, const std::string& where, const char* field) {
  try {
    return ParseInt(tok, field);
  } catch (const InputError&) {
    ThrowInput("{}: field {} value '{}' is not an integer", where, field, tok);
  }
}

uint32_t Id32(const std::string& tok, const std::string& where, const char* field) {
  const int64_t v = Int(tok, where, field);
  if (v < 0 || v > int64_t(UINT32_MAX)) ThrowInput("{}: field {} = {} is out of range", where, field, v);
  return static_cast<uint32_t>(v);
}

std::string Fmt(double v) { return fmt::format("{}", v); }

void CheckCamera(const ColmapCamera& c, const std::string& where) {
  const int n = ColmapModelNumParams(c.model);
  if (n < 0) ThrowInput("{}: unknown camera model '{}'", where, c.model);
  if (static_cast<int>(c.params.size()) != n)
    ThrowInput("{}: camera model {} needs {} parameters, got {}", where, c.model, n, c.params.size());
  if (c.width == 0 || c.height == 0 || c.width > 1000000 || c.height > 1000000)
    ThrowInput("{}: camera {} has invalid size {}x{}", where, c.camera_id, c.width, c.height);
  for (double p : c.params)
    if (!Finite(p)) ThrowInput("{}: camera {} has a non-finite parameter", where, c.camera_id);
  if (!(c.params[0] > 0)) ThrowInput("{}: camera {} has focal length {} <= 0", where, c.camera_id, c.params[0]);
}

void CheckQuaternion(const Eigen::Quaterniond& q, const std::string& where) {
  const double n = q.norm();
  if (!Finite(n) || n < 1e-12) ThrowInput("{}: quaternion has norm {} (not a rotation)", where, n);
}

}  // namespace

// ---------------------------------------------------------------- model ids
int ColmapModelId(const std::string& model) {
  for (const auto& m : kModels)
    if (model == m.name) return m.id;
  return -1;
}
std::string ColmapModelName(int id) {
  for (const auto& m : kModels)
    if (id == m.id) return m.name;
  return "";
}
int ColmapModelNumParams(const std::string& model) {
  for (const auto& m : kModels)
    if (model == m.name) return m.num_params;
  return -1;
}

Camera ColmapCamera::ToCamera() const {
  return CameraFromColmap(model, static_cast<int>(width), static_cast<int>(height), params);
}

ColmapCamera ColmapCamera::FromCamera(const Camera& camera, uint32_t camera_id, const std::string& forced_model) {
  ColmapCamera c;
  c.camera_id = camera_id;
  c.width = static_cast<uint64_t>(camera.width);
  c.height = static_cast<uint64_t>(camera.height);
  CameraToColmap(camera, &c.model, &c.params, forced_model);
  return c;
}

void ColmapImage::SetCamFromWorld(const Rigid3d& cam_from_world) {
  rotation = cam_from_world.rotation.normalized();
  translation = cam_from_world.translation;
}

// ---------------------------------------------------------------- model operations
void ColmapModel::Validate(const std::string& what) const {
  for (const auto& [id, c] : cameras) CheckCamera(c, fmt::format("{}: camera {}", what, id));
  for (const auto& [id, im] : images) {
    if (!cameras.count(im.camera_id))
      ThrowInput("{}: image {} ('{}') refers to camera {} which is not in the model", what, id, im.name, im.camera_id);
    CheckQuaternion(im.rotation, fmt::format("{}: image {}", what, id));
    for (size_t k = 0; k < im.points2d.size(); ++k) {
      const auto& p = im.points2d[k];
      if (!Finite(p.xy.x()) || !Finite(p.xy.y()))
        ThrowInput("{}: image {} keypoint {} is not finite", what, id, k);
      if (p.point3d_id >= 0 && !points3d.count(static_cast<uint64_t>(p.point3d_id)))
        ThrowInput("{}: image {} keypoint {} refers to point3D {} which is not in the model", what, id, k,
                   p.point3d_id);
    }
  }
  for (const auto& [id, p] : points3d) {
    if (!p.xyz.allFinite()) ThrowInput("{}: point3D {} has non-finite coordinates", what, id);
    for (const auto& t : p.track) {
      const auto it = images.find(t.image_id);
      if (it == images.end())
        ThrowInput("{}: point3D {} track refers to image {} which is not in the model", what, id, t.image_id);
      if (t.point2d_idx >= it->second.points2d.size())
        ThrowInput("{}: point3D {} track refers to keypoint {} of image {} which has only {}", what, id,
                   t.point2d_idx, t.image_id, it->second.points2d.size());
    }
  }
}

int64_t ColmapModel::FindImage(const std::string& name) const {
  for (const auto& [id, im] : images)
    if (im.name == name) return id;
  // also accept a match on the file name without directory
  for (const auto& [id, im] : images) {
    const size_t s = im.name.find_last_of('/');
    if (s != std::string::npos && im.name.substr(s + 1) == name) return id;
  }
  return -1;
}

void ColmapModel::Transform(const Sim3d& new_from_old) {
  for (auto& [id, p] : points3d) p.xyz = new_from_old.Apply(p.xyz);
  for (auto& [id, im] : images) im.SetCamFromWorld(new_from_old.TransformPose(im.CamFromWorld()));
}

void ColmapModel::RelinkObservations() {
  for (auto& [id, im] : images)
    for (auto& p : im.points2d) p.point3d_id = -1;
  for (const auto& [pid, p] : points3d)
    for (const auto& t : p.track) {
      auto it = images.find(t.image_id);
      if (it != images.end() && t.point2d_idx < it->second.points2d.size())
        it->second.points2d[t.point2d_idx].point3d_id = static_cast<int64_t>(pid);
    }
}

// ---------------------------------------------------------------- text parsing
void ParseColmapCamerasText(const std::string& text, const std::string& name, ColmapModel* model) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (IsBlankOrComment(line)) continue;
    const std::string where = fmt::format("{}:{}", name, line_no);
    const auto t = Tokens(line);
    if (t.size() < 5) ThrowInput("{}: expected 'CAMERA_ID MODEL WIDTH HEIGHT PARAMS...', got '{}'", where, line);
    ColmapCamera c;
    c.camera_id = Id32(t[0], where, "CAMERA_ID");
    c.model = t[1];
    const int64_t w = Int(t[2], where, "WIDTH"), h = Int(t[3], where, "HEIGHT");
    if (w <= 0 || h <= 0) ThrowInput("{}: invalid image size {}x{}", where, w, h);
    c.width = static_cast<uint64_t>(w);
    c.height = static_cast<uint64_t>(h);
    for (size_t k = 4; k < t.size(); ++k) c.params.push_back(Num(t[k], where, "PARAMS"));
    CheckCamera(c, where);
    if (!model->cameras.emplace(c.camera_id, c).second) ThrowInput("{}: duplicate camera id {}", where, c.camera_id);
  }
}

void ParseColmapImagesText(const std::string& text, const std::string& name, ColmapModel* model) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (IsBlankOrComment(line)) continue;
    const std::string where = fmt::format("{}:{}", name, line_no);
    // IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME (the name is the rest of the line)
    std::istringstream ls(line);
    std::vector<std::string> t(9);
    for (auto& s : t)
      if (!(ls >> s)) ThrowInput("{}: expected 'IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME', got '{}'", where, line);
    std::string image_name;
    std::getline(ls, image_name);
    const size_t b = image_name.find_first_not_of(" \t"), e = image_name.find_last_not_of(" \t\r");
    if (b == std::string::npos) ThrowInput("{}: image without a NAME", where);
    image_name = image_name.substr(b, e - b + 1);
    ColmapImage im;
    im.image_id = Id32(t[0], where, "IMAGE_ID");
    im.rotation = Eigen::Quaterniond(Num(t[1], where, "QW"), Num(t[2], where, "QX"), Num(t[3], where, "QY"),
                                     Num(t[4], where, "QZ"));
    CheckQuaternion(im.rotation, where);
    im.translation = {Num(t[5], where, "TX"), Num(t[6], where, "TY"), Num(t[7], where, "TZ")};
    im.camera_id = Id32(t[8], where, "CAMERA_ID");
    im.name = image_name;
    // The points line follows directly (it may be empty).
    std::string pts;
    if (!std::getline(in, pts)) ThrowInput("{}: image {} has no POINTS2D line", where, im.image_id);
    ++line_no;
    const std::string pwhere = fmt::format("{}:{}", name, line_no);
    const auto pt = Tokens(pts);
    if (pt.size() % 3 != 0)
      ThrowInput("{}: POINTS2D line of image {} has {} values (not a multiple of 3: X Y POINT3D_ID)", pwhere,
                 im.image_id, pt.size());
    im.points2d.resize(pt.size() / 3);
    for (size_t k = 0; k < im.points2d.size(); ++k) {
      im.points2d[k].xy = {Num(pt[3 * k], pwhere, "X"), Num(pt[3 * k + 1], pwhere, "Y")};
      const int64_t pid = Int(pt[3 * k + 2], pwhere, "POINT3D_ID");
      if (pid < -1) ThrowInput("{}: POINT3D_ID {} is invalid", pwhere, pid);
      im.points2d[k].point3d_id = pid;
    }
    if (!model->images.emplace(im.image_id, std::move(im)).second)
      ThrowInput("{}: duplicate image id {}", where, t[0]);
  }
}

void ParseColmapPoints3DText(const std::string& text, const std::string& name, ColmapModel* model) {
  std::istringstream in(text);
  std::string line;
  int line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (IsBlankOrComment(line)) continue;
    const std::string where = fmt::format("{}:{}", name, line_no);
    const auto t = Tokens(line);
    if (t.size() < 8 || (t.size() - 8) % 2 != 0)
      ThrowInput("{}: expected 'POINT3D_ID X Y Z R G B ERROR (IMAGE_ID POINT2D_IDX)...', got {} values", where,
                 t.size());
    ColmapPoint3D p;
    const int64_t id = Int(t[0], where, "POINT3D_ID");
    if (id < 0) ThrowInput("{}: POINT3D_ID {} is negative", where, id);
    p.point3d_id = static_cast<uint64_t>(id);
    p.xyz = {Num(t[1], where, "X"), Num(t[2], where, "Y"), Num(t[3], where, "Z")};
    const int64_t r = Int(t[4], where, "R"), g = Int(t[5], where, "G"), b = Int(t[6], where, "B");
    if (r < 0 || r > 255 || g < 0 || g > 255 || b < 0 || b > 255)
      ThrowInput("{}: colour ({}, {}, {}) is outside 0..255", where, r, g, b);
    p.r = static_cast<uint8_t>(r);
    p.g = static_cast<uint8_t>(g);
    p.b = static_cast<uint8_t>(b);
    p.error = Num(t[7], where, "ERROR");
    for (size_t k = 8; k < t.size(); k += 2)
      p.track.push_back({Id32(t[k], where, "IMAGE_ID"), Id32(t[k + 1], where, "POINT2D_IDX")});
    if (!model->points3d.emplace(p.point3d_id, std::move(p)).second)
      ThrowInput("{}: duplicate point3D id {}", where, id);
  }
}

// ---------------------------------------------------------------- binary parsing
void ParseColmapCamerasBinary(const std::string& bytes, const std::string& name, ColmapModel* model) {
  Cursor c(bytes, name);
  const uint64_t n = c.ReadCount("num_cameras", 4 + 4 + 8 + 8 + 8 * 3);
  for (uint64_t i = 0; i < n; ++i) {
    ColmapCamera cam;
    cam.camera_id = c.Read<uint32_t>("camera_id");
    const int32_t model_id = c.Read<int32_t>("model_id");
    cam.model = ColmapModelName(model_id);
    const std::string where = fmt::format("{}: camera {} (record {})", name, cam.camera_id, i);
    if (cam.model.empty()) ThrowInput("{}: unknown model id {}", where, model_id);
    cam.width = c.Read<uint64_t>("width");
    cam.height = c.Read<uint64_t>("height");
    const int np = ColmapModelNumParams(cam.model);
    for (int k = 0; k < np; ++k) cam.params.push_back(c.Read<double>("params"));
    CheckCamera(cam, where);
    if (!model->cameras.emplace(cam.camera_id, cam).second) ThrowInput("{}: duplicate camera id", where);
  }
  c.ExpectEnd();
}

void ParseColmapImagesBinary(const std::string& bytes, const std::string& name, ColmapModel* model) {
  Cursor c(bytes, name);
  const uint64_t n = c.ReadCount("num_reg_images", 4 + 7 * 8 + 4 + 1 + 8);
  for (uint64_t i = 0; i < n; ++i) {
    ColmapImage im;
    im.image_id = c.Read<uint32_t>("image_id");
    const std::string where = fmt::format("image {} (record {})", im.image_id, i);
    const double qw = c.ReadFinite("qw", where), qx = c.ReadFinite("qx", where), qy = c.ReadFinite("qy", where),
                 qz = c.ReadFinite("qz", where);
    im.rotation = Eigen::Quaterniond(qw, qx, qy, qz);
    CheckQuaternion(im.rotation, name + ": " + where);
    im.translation.x() = c.ReadFinite("tx", where);
    im.translation.y() = c.ReadFinite("ty", where);
    im.translation.z() = c.ReadFinite("tz", where);
    im.camera_id = c.Read<uint32_t>("camera_id");
    im.name = c.ReadString("name");
    if (im.name.empty()) ThrowInput("{}: {} has an empty name", name, where);
    const uint64_t np = c.ReadCount("num_points2D", 24);
    im.points2d.resize(np);
    for (uint64_t k = 0; k < np; ++k) {
      im.points2d[k].xy.x() = c.ReadFinite("x", where);
      im.points2d[k].xy.y() = c.ReadFinite("y", where);
      const uint64_t pid = c.Read<uint64_t>("point3D_id");
      im.points2d[k].point3d_id = pid == UINT64_MAX ? -1 : static_cast<int64_t>(pid);
      if (im.points2d[k].point3d_id < -1) ThrowInput("{}: {} keypoint {} has invalid point3D_id", name, where, k);
    }
    if (!model->images.emplace(im.image_id, std::move(im)).second)
      ThrowInput("{}: {}: duplicate image id", name, where);
  }
  c.ExpectEnd();
}

void ParseColmapPoints3DBinary(const std::string& bytes, const std::string& name, ColmapModel* model) {
  Cursor c(bytes, name);
  const uint64_t n = c.ReadCount("num_points3D", 8 + 24 + 3 + 8 + 8);
  for (uint64_t i = 0; i < n; ++i) {
    ColmapPoint3D p;
    p.point3d_id = c.Read<uint64_t>("point3D_id");
    const std::string where = fmt::format("point3D {} (record {})", p.point3d_id, i);
    p.xyz.x() = c.ReadFinite("x", where);
    p.xyz.y() = c.ReadFinite("y", where);
    p.xyz.z() = c.ReadFinite("z", where);
    p.r = c.Read<uint8_t>("r");
    p.g = c.Read<uint8_t>("g");
    p.b = c.Read<uint8_t>("b");
    p.error = c.Read<double>("error");
    const uint64_t nt = c.ReadCount("track_length", 8);
    p.track.resize(nt);
    for (auto& t : p.track) {
      t.image_id = c.Read<uint32_t>("image_id");
      t.point2d_idx = c.Read<uint32_t>("point2D_idx");
    }
    if (!model->points3d.emplace(p.point3d_id, std::move(p)).second)
      ThrowInput("{}: {}: duplicate point3D id", name, where);
  }
  c.ExpectEnd();
}

// ---------------------------------------------------------------- file readers
ColmapModel ReadColmapModelText(const std::string& dir) {
  ColmapModel m;
  const std::string cams = JoinPath(dir, "cameras.txt"), ims = JoinPath(dir, "images.txt"),
                    pts = JoinPath(dir, "points3D.txt");
  ParseColmapCamerasText(ReadFileToString(cams, kMaxModelFileBytes), cams, &m);
  ParseColmapImagesText(ReadFileToString(ims, kMaxModelFileBytes), ims, &m);
  ParseColmapPoints3DText(ReadFileToString(pts, kMaxModelFileBytes), pts, &m);
  m.Validate(dir);
  return m;
}

ColmapModel ReadColmapModelBinary(const std::string& dir) {
  ColmapModel m;
  const std::string cams = JoinPath(dir, "cameras.bin"), ims = JoinPath(dir, "images.bin"),
                    pts = JoinPath(dir, "points3D.bin");
  ParseColmapCamerasBinary(ReadFileToString(cams, kMaxModelFileBytes), cams, &m);
  ParseColmapImagesBinary(ReadFileToString(ims, kMaxModelFileBytes), ims, &m);
  ParseColmapPoints3DBinary(ReadFileToString(pts, kMaxModelFileBytes), pts, &m);
  m.Validate(dir);
  return m;
}

ColmapModel ReadColmapModel(const std::string& dir) {
  auto has = [&](const char* ext) {
    return FileExists(JoinPath(dir, std::string("cameras") + ext)) &&
           FileExists(JoinPath(dir, std::string("images") + ext)) &&
           FileExists(JoinPath(dir, std::string("points3D") + ext));
  };
  if (has(".bin")) return ReadColmapModelBinary(dir);
  if (has(".txt")) return ReadColmapModelText(dir);
  ThrowInput("{}: not a COLMAP model folder (needs cameras, images and points3D as .bin or .txt)", dir);
}

size_t CountColmapImages(const std::string& dir) { return ReadColmapModel(dir).images.size(); }

// ---------------------------------------------------------------- writers
void WriteColmapModelText(const ColmapModel& model, const std::string& dir) {
  EnsureDirectory(dir);
  std::string s = "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
  s += fmt::format("# Number of cameras: {}\n", model.cameras.size());
  for (const auto& [id, c] : model.cameras) {
    s += fmt::format("{} {} {} {}", id, c.model, c.width, c.height);
    for (double p : c.params) s += " " + Fmt(p);
    s += "\n";
  }
  WriteFileAtomic(JoinPath(dir, "cameras.txt"), s);

  s = "# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
      "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  s += fmt::format("# Number of images: {}\n", model.images.size());
  for (const auto& [id, im] : model.images) {
    s += fmt::format("{} {} {} {} {} {} {} {} {} {}\n", id, Fmt(im.rotation.w()), Fmt(im.rotation.x()),
                     Fmt(im.rotation.y()), Fmt(im.rotation.z()), Fmt(im.translation.x()), Fmt(im.translation.y()),
                     Fmt(im.translation.z()), im.camera_id, im.name);
    for (size_t k = 0; k < im.points2d.size(); ++k) {
      if (k) s += ' ';
      s += Fmt(im.points2d[k].xy.x()) + " " + Fmt(im.points2d[k].xy.y()) + " " +
           std::to_string(im.points2d[k].point3d_id);
    }
    s += "\n";
  }
  WriteFileAtomic(JoinPath(dir, "images.txt"), s);

  s = "# 3D point list with one line of data per point:\n"
      "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n";
  s += fmt::format("# Number of points: {}\n", model.points3d.size());
  for (const auto& [id, p] : model.points3d) {
    s += fmt::format("{} {} {} {} {} {} {} {}", id, Fmt(p.xyz.x()), Fmt(p.xyz.y()), Fmt(p.xyz.z()), int(p.r), int(p.g),
                     int(p.b), Fmt(p.error));
    for (const auto& t : p.track) s += fmt::format(" {} {}", t.image_id, t.point2d_idx);
    s += "\n";
  }
  WriteFileAtomic(JoinPath(dir, "points3D.txt"), s);
}

void WriteColmapModelBinary(const ColmapModel& model, const std::string& dir) {
  EnsureDirectory(dir);
  std::string s;
  Append<uint64_t>(&s, model.cameras.size());
  for (const auto& [id, c] : model.cameras) {
    const int mid = ColmapModelId(c.model);
    if (mid < 0) ThrowInput("camera {}: unknown model '{}'", id, c.model);
    Append<uint32_t>(&s, id);
    Append<int32_t>(&s, mid);
    Append<uint64_t>(&s, c.width);
    Append<uint64_t>(&s, c.height);
    for (double p : c.params) Append<double>(&s, p);
  }
  WriteFileAtomic(JoinPath(dir, "cameras.bin"), s);

  s.clear();
  Append<uint64_t>(&s, model.images.size());
  for (const auto& [id, im] : model.images) {
    Append<uint32_t>(&s, id);
    for (double v : {im.rotation.w(), im.rotation.x(), im.rotation.y(), im.rotation.z()}) Append<double>(&s, v);
    for (int k = 0; k < 3; ++k) Append<double>(&s, im.translation[k]);
    Append<uint32_t>(&s, im.camera_id);
    s.append(im.name);
    s.push_back('\0');
    Append<uint64_t>(&s, im.points2d.size());
    for (const auto& p : im.points2d) {
      Append<double>(&s, p.xy.x());
      Append<double>(&s, p.xy.y());
      Append<uint64_t>(&s, p.point3d_id < 0 ? UINT64_MAX : static_cast<uint64_t>(p.point3d_id));
    }
  }
  WriteFileAtomic(JoinPath(dir, "images.bin"), s);

  s.clear();
  Append<uint64_t>(&s, model.points3d.size());
  for (const auto& [id, p] : model.points3d) {
    Append<uint64_t>(&s, id);
    for (int k = 0; k < 3; ++k) Append<double>(&s, p.xyz[k]);
    Append<uint8_t>(&s, p.r);
    Append<uint8_t>(&s, p.g);
    Append<uint8_t>(&s, p.b);
    Append<double>(&s, p.error);
    Append<uint64_t>(&s, p.track.size());
    for (const auto& t : p.track) {
      Append<uint32_t>(&s, t.image_id);
      Append<uint32_t>(&s, t.point2d_idx);
    }
  }
  WriteFileAtomic(JoinPath(dir, "points3D.bin"), s);
}

}  // namespace rivermetry
