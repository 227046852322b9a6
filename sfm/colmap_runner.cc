#include "sfm/colmap_runner.h"

#include <sqlite3.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>

#include <opencv2/imgcodecs.hpp>

#include "core/error.h"
#include "core/file_util.h"
#include "core/log.h"
#include "sfm/colmap_model.h"
#include "sfm/exif.h"
#include "sfm/process.h"

namespace fs = std::filesystem;

namespace rivermetry {

void ColmapOptions::Check() const {
  RM_CHECK_OPTION(!colmap_binary.empty(), "colmap_binary", colmap_binary);
  RM_CHECK_OPTION(ColmapModelNumParams(camera_model) > 0, "camera_model", camera_model);
  RM_CHECK_OPTION(max_num_features >= 100, "max_num_features", max_num_features);
  RM_CHECK_OPTION(max_image_size >= 100, "max_image_size", max_image_size);
  RM_CHECK_OPTION(sift_first_octave >= -1 && sift_first_octave <= 2, "sift_first_octave", sift_first_octave);
  RM_CHECK_OPTION(sift_max_orientations >= 1 && sift_max_orientations <= 4, "sift_max_orientations",
                  sift_max_orientations);
  RM_CHECK_OPTION(matcher == "auto" || matcher == "exhaustive" || matcher == "sequential" || matcher == "spatial",
                  "matcher", matcher);
  RM_CHECK_OPTION(exhaustive_max_images >= 2, "exhaustive_max_images", exhaustive_max_images);
  RM_CHECK_OPTION(sequential_overlap >= 1, "sequential_overlap", sequential_overlap);
  RM_CHECK_OPTION(spatial_max_neighbors >= 1, "spatial_max_neighbors", spatial_max_neighbors);
  RM_CHECK_OPTION(spatial_max_distance_m > 0, "spatial_max_distance_m", spatial_max_distance_m);
  RM_CHECK_OPTION(num_threads >= 1, "num_threads", num_threads);
  RM_CHECK_OPTION(nice_increment >= 0 && nice_increment <= 19, "nice_increment", nice_increment);
  RM_CHECK_OPTION(stage_timeout_s > 0, "stage_timeout_s", stage_timeout_s);
  RM_CHECK_OPTION(min_registered_fraction >= 0 && min_registered_fraction <= 1, "min_registered_fraction",
                  min_registered_fraction);
  RM_CHECK_OPTION(init_min_tri_angle_deg > 0 && init_min_tri_angle_deg < 90, "init_min_tri_angle_deg",
                  init_min_tri_angle_deg);
  RM_CHECK_OPTION(init_min_num_inliers >= 5, "init_min_num_inliers", init_min_num_inliers);
  RM_CHECK_OPTION(abs_pose_min_num_inliers >= 4, "abs_pose_min_num_inliers", abs_pose_min_num_inliers);
  RM_CHECK_OPTION(min_num_matches >= 5, "min_num_matches", min_num_matches);
  if (known_intrinsics) intrinsics.Check();
}

namespace {

std::string Lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Checks a JPEG ends with the EOI marker (FF D9), allowing a little trailing padding.
bool JpegComplete(const std::string& path) {
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) return false;
  const std::streamoff size = f.tellg();
  const std::streamoff n = std::min<std::streamoff>(size, 4096);
  f.seekg(size - n);
  std::string tail(static_cast<size_t>(n), '\0');
  f.read(tail.data(), n);
  for (std::streamoff i = n - 2; i >= 0; --i)
    if (static_cast<unsigned char>(tail[i]) == 0xFF && static_cast<unsigned char>(tail[i + 1]) == 0xD9) return true;
  return false;
}

// Counts from COLMAP's SQLite database.
struct DbCounts {
  size_t images = 0, images_with_keypoints = 0, verified_pairs = 0;
};
DbCounts ReadDatabaseCounts(const std::string& db_path) {
  DbCounts c;
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READONLY, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    ThrowProcessing("COLMAP database {} cannot be opened", db_path);
  }
  auto count = [&](const char* sql) -> size_t {
    sqlite3_stmt* st = nullptr;
    size_t v = 0;
    if (sqlite3_prepare_v2(db, sql, -1, &st, nullptr) == SQLITE_OK && sqlite3_step(st) == SQLITE_ROW)
      v = static_cast<size_t>(sqlite3_column_int64(st, 0));
    sqlite3_finalize(st);
    return v;
  };
  c.images = count("SELECT COUNT(*) FROM images");
  c.images_with_keypoints = count("SELECT COUNT(*) FROM keypoints WHERE rows > 0");
  c.verified_pairs = count("SELECT COUNT(*) FROM two_view_geometries WHERE rows >= 15");
  sqlite3_close(db);
  return c;
}

// Writes camera-centre priors into the database's images table; returns how many images received one.
size_t WritePositionPriors(const std::string& db_path, const std::map<std::string, Eigen::Vector3d>& priors) {
  sqlite3* db = nullptr;
  if (sqlite3_open_v2(db_path.c_str(), &db, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    sqlite3_close(db);
    ThrowProcessing("COLMAP database {} cannot be opened for writing", db_path);
  }
  sqlite3_stmt* st = nullptr;
  if (sqlite3_prepare_v2(db, "UPDATE images SET prior_tx = ?1, prior_ty = ?2, prior_tz = ?3 WHERE name = ?4", -1, &st,
                         nullptr) != SQLITE_OK) {
    const std::string msg = sqlite3_errmsg(db);
    sqlite3_close(db);
    ThrowProcessing("COLMAP database {}: cannot prepare the position-prior update ({})", db_path, msg);
  }
  size_t updated = 0;
  sqlite3_exec(db, "BEGIN", nullptr, nullptr, nullptr);
  for (const auto& [name, c] : priors) {
    sqlite3_reset(st);
    for (int k = 0; k < 3; ++k) sqlite3_bind_double(st, k + 1, c[k]);
    sqlite3_bind_text(st, 4, name.c_str(), -1, SQLITE_TRANSIENT);
    if (sqlite3_step(st) != SQLITE_DONE) {
      const std::string msg = sqlite3_errmsg(db);
      sqlite3_finalize(st);
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      sqlite3_close(db);
      ThrowProcessing("COLMAP database {}: writing the position prior of {} failed ({})", db_path, name, msg);
    }
    updated += static_cast<size_t>(sqlite3_changes(db));
  }
  sqlite3_finalize(st);
  const bool ok = sqlite3_exec(db, "COMMIT", nullptr, nullptr, nullptr) == SQLITE_OK;
  sqlite3_close(db);
  if (!ok) ThrowProcessing("COLMAP database {}: committing the position priors failed", db_path);
  return updated;
}

// Progress from COLMAP's "[i/N]" log lines.
class LogProgress {
 public:
  LogProgress(std::string label, std::string log) : label_(std::move(label)), log_(std::move(log)) {}
  void Poll(double elapsed_s) {
    const std::string tail = FileTail(log_, 12, 4096);
    static const std::regex re(R"(\[(\d+)/(\d+)\])");
    std::smatch m, last;
    std::string::const_iterator it = tail.begin();
    bool found = false;
    while (std::regex_search(it, tail.end(), m, re)) {
      last = m;
      found = true;
      it = m.suffix().first;
    }
    if (found) {
      const int64_t done = std::stoll(last[1]), total = std::stoll(last[2]);
      if (!progress_ || total != total_) {
        progress_ = std::make_unique<Progress>(label_, total, "steps");
        total_ = total;
      }
      progress_->Update(done);
    } else if (elapsed_s - last_log_ >= 30) {
      last_log_ = elapsed_s;
      LogInfo("{}: running for {:.0f} s", label_, elapsed_s);
    }
  }

 private:
  std::string label_, log_;
  std::unique_ptr<Progress> progress_;
  int64_t total_ = -1;
  double last_log_ = 0;
};

ProcessResult RunColmapStage(const std::string& stage, const std::vector<std::string>& argv,
                             const std::string& work_dir, const ColmapOptions& o) {
  ProcessOptions po;
  po.timeout_s = o.stage_timeout_s;
  po.stdout_path = JoinPath(work_dir, "logs/" + stage + ".out.log");
  po.stderr_path = JoinPath(work_dir, "logs/" + stage + ".log");
  po.extra_env = {{"QT_QPA_PLATFORM", "offscreen"}};
  po.nice_increment = o.nice_increment;
  LogProgress lp("sfm: " + stage, po.stdout_path);  // COLMAP prints "[i/N]" progress on stdout
  po.on_poll = [&lp](double t) { lp.Poll(t); };
  po.poll_interval_s = 2.0;
  const ProcessResult r = RunProcess(argv, po);
  CheckProcessResult("sfm " + stage, argv, r, po.stderr_path);
  LogInfo("sfm: {} done in {:.1f} s", stage, r.seconds);
  return r;
}

}  // namespace

std::vector<std::string> ListUsableImages(const std::string& images_dir, std::vector<std::string>* rejected) {
  if (!fs::is_directory(images_dir)) ThrowInput("sfm: image folder '{}' does not exist", images_dir);
  static const std::set<std::string> kExt = {".jpg", ".jpeg", ".png", ".tif", ".tiff"};
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(images_dir)) {
    if (!e.is_regular_file()) continue;
    if (kExt.count(Lower(e.path().extension().string()))) names.push_back(e.path().filename().string());
  }
  std::sort(names.begin(), names.end());
  std::vector<std::string> usable;
  for (const auto& n : names) {
    const std::string path = JoinPath(images_dir, n);
    std::string reason;
    const std::string ext = Lower(fs::path(n).extension().string());
    if ((ext == ".jpg" || ext == ".jpeg") && !JpegComplete(path)) reason = "truncated JPEG (no end marker)";
    if (reason.empty()) {
      const cv::Mat im = cv::imread(path, cv::IMREAD_REDUCED_GRAYSCALE_8);
      if (im.empty()) reason = "cannot be decoded";
    }
    if (reason.empty()) {
      usable.push_back(n);
    } else {
      LogWarning("sfm: image {} skipped: {}", path, reason);
      if (rejected) rejected->push_back(n + ": " + reason);
    }
  }
  if (usable.empty())
    ThrowInput("sfm: image folder '{}' has no usable images ({} candidates with jpg/png/tif extension{})", images_dir,
               names.size(), names.empty() ? "" : ", all unreadable");
  return usable;
}

ColmapRunReport RunColmapReconstruction(const std::string& images_dir, const std::string& work_dir,
                                        const ColmapOptions& o,
                                        const std::map<std::string, Eigen::Vector3d>& position_priors) {
  o.Check();
  ColmapRunReport rep;
  rep.input_images = ListUsableImages(images_dir, &rep.rejected_images);
  if (rep.input_images.size() < 2)
    ThrowInput("sfm: image folder '{}' has only {} usable image(s); at least 2 are needed", images_dir,
               rep.input_images.size());
  EnsureDirectory(work_dir);
  EnsureDirectory(JoinPath(work_dir, "logs"));
  const std::string db = JoinPath(work_dir, "database.db");
  fs::remove(db);
  fs::remove(db + "-shm");
  fs::remove(db + "-wal");
  std::string list;
  for (const auto& n : rep.input_images) list += n + "\n";
  const std::string list_path = JoinPath(work_dir, "image_list.txt");
  WriteFileAtomic(list_path, list);
  const std::string threads = std::to_string(o.num_threads);

  // ---- matcher, chosen before anything runs (a spatial matcher without positions fails here).
  // Position priors from the caller (a GNSS CSV) go into the database; with them on every image the spatial
  // matcher pairs each image with its neighbours in metres (is_gps 0). Without them, EXIF GPS (is_gps 1).
  size_t with_prior = 0;
  for (const auto& n : rep.input_images) with_prior += position_priors.count(n);
  const bool priors_cover = with_prior == rep.input_images.size();
  auto exif_gps = [&] {
    try {
      return ReadExifGps(JoinPath(images_dir, rep.input_images.front())).has_value();
    } catch (const InputError&) {
      return false;
    }
  };
  std::string matcher = o.matcher;
  bool spatial_from_exif = false;
  if (matcher == "auto") {
    if (static_cast<int>(rep.input_images.size()) <= o.exhaustive_max_images) {
      matcher = "exhaustive";
    } else if (priors_cover) {
      matcher = "spatial";
    } else if (exif_gps()) {
      matcher = "spatial";
      spatial_from_exif = true;
    } else {
      matcher = "sequential";
      if (with_prior > 0)
        LogWarning("sfm: GNSS positions cover {} of {} images, too few for spatial matching; matching in file order",
                   with_prior, rep.input_images.size());
    }
  } else if (matcher == "spatial" && !priors_cover) {
    if (!exif_gps())
      ThrowInput("sfm: matcher 'spatial' needs camera positions: a GNSS CSV naming every image ({} of {} named) or "
                 "EXIF GPS in the photos ({} has none)", with_prior, rep.input_images.size(),
                 JoinPath(images_dir, rep.input_images.front()));
    spatial_from_exif = true;
  }

  // ---- feature extraction
  std::vector<std::string> argv = {o.colmap_binary, "feature_extractor", "--database_path", db, "--image_path",
                                   images_dir, "--image_list_path", list_path,
                                   "--ImageReader.single_camera", o.single_camera ? "1" : "0",
                                   "--SiftExtraction.use_gpu", "0", "--SiftExtraction.num_threads", threads,
                                   "--SiftExtraction.max_num_features", std::to_string(o.max_num_features),
                                   "--SiftExtraction.max_image_size", std::to_string(o.max_image_size),
                                   "--SiftExtraction.first_octave", std::to_string(o.sift_first_octave),
                                   "--SiftExtraction.max_num_orientations", std::to_string(o.sift_max_orientations)};
  if (o.known_intrinsics) {
    std::string model;
    std::vector<double> params;
    CameraToColmap(o.intrinsics, &model, &params, "OPENCV");
    std::string p;
    for (double v : params) p += (p.empty() ? "" : ",") + fmt::format("{}", v);
    argv.insert(argv.end(), {"--ImageReader.camera_model", model, "--ImageReader.camera_params", p});
  } else {
    argv.insert(argv.end(), {"--ImageReader.camera_model", o.camera_model});
  }
  {
    const ProcessResult pr = RunColmapStage("feature_extractor", argv, work_dir, o);
    rep.extraction_s = pr.seconds;
    rep.extraction_mib = pr.peak_memory_mib;
  }
  DbCounts counts = ReadDatabaseCounts(db);
  rep.images_with_keypoints = counts.images_with_keypoints;
  if (counts.images_with_keypoints < rep.input_images.size())
    LogWarning("sfm: COLMAP extracted features for only {} of {} images (see {}/logs/feature_extractor.log)",
               counts.images_with_keypoints, rep.input_images.size(), work_dir);
  if (counts.images_with_keypoints < 2)
    ThrowProcessing("sfm feature extraction: COLMAP extracted features for {} of {} images in '{}' (log tail: {})",
                    counts.images_with_keypoints, rep.input_images.size(), images_dir,
                    FileTail(JoinPath(work_dir, "logs/feature_extractor.log")));

  // ---- matching
  if (matcher == "spatial" && !spatial_from_exif) {
    const size_t written = WritePositionPriors(db, position_priors);
    if (written < rep.input_images.size())
      LogWarning("sfm: position priors written for {} of {} images in {}", written, rep.input_images.size(), db);
  }
  rep.matcher = matcher;
  if (matcher == "spatial") rep.matcher += spatial_from_exif ? " (EXIF GPS)" : " (GNSS positions)";
  argv = {o.colmap_binary, matcher + "_matcher", "--database_path", db, "--SiftMatching.use_gpu", "0",
          "--SiftMatching.num_threads", threads};
  if (matcher == "sequential")
    argv.insert(argv.end(), {"--SequentialMatching.overlap", std::to_string(o.sequential_overlap),
                             "--SequentialMatching.quadratic_overlap", "1"});
  if (matcher == "spatial")
    argv.insert(argv.end(), {"--SpatialMatching.is_gps", spatial_from_exif ? "1" : "0",
                             "--SpatialMatching.ignore_z", "1",
                             "--SpatialMatching.max_num_neighbors", std::to_string(o.spatial_max_neighbors),
                             "--SpatialMatching.max_distance", fmt::format("{}", o.spatial_max_distance_m)});
  {
    const ProcessResult pr = RunColmapStage(matcher + "_matcher", argv, work_dir, o);
    rep.matching_s = pr.seconds;
    rep.matching_mib = pr.peak_memory_mib;
  }
  counts = ReadDatabaseCounts(db);
  rep.verified_pairs = counts.verified_pairs;
  if (counts.verified_pairs == 0)
    ThrowProcessing("sfm matching: no image pair of '{}' has a verified two-view geometry (the images do not "
                    "overlap or have too little texture)", images_dir);

  // ---- mapping
  const std::string sparse = JoinPath(work_dir, "sparse");
  fs::remove_all(sparse);
  EnsureDirectory(sparse);
  argv = {o.colmap_binary, "mapper", "--database_path", db, "--image_path", images_dir, "--output_path", sparse,
          "--image_list_path", list_path, "--Mapper.num_threads", threads,
          "--Mapper.init_min_tri_angle", fmt::format("{}", o.init_min_tri_angle_deg),
          "--Mapper.init_min_num_inliers", std::to_string(o.init_min_num_inliers),
          "--Mapper.abs_pose_min_num_inliers", std::to_string(o.abs_pose_min_num_inliers),
          "--Mapper.min_num_matches", std::to_string(o.min_num_matches)};
  if (o.known_intrinsics)
    argv.insert(argv.end(), {"--Mapper.ba_refine_focal_length", "0", "--Mapper.ba_refine_principal_point", "0",
                             "--Mapper.ba_refine_extra_params", "0"});
  {
    const ProcessResult pr = RunColmapStage("mapper", argv, work_dir, o);
    rep.mapping_s = pr.seconds;
    rep.mapping_mib = pr.peak_memory_mib;
  }

  size_t best = 0;
  for (const auto& e : fs::directory_iterator(sparse)) {
    if (!e.is_directory()) continue;
    ++rep.num_models;
    const ColmapModel m = ReadColmapModel(e.path().string());
    if (m.images.size() > best) {
      best = m.images.size();
      rep.model_dir = e.path().string();
      rep.points3d = m.points3d.size();
      rep.unregistered_images.clear();
      std::set<std::string> reg;
      for (const auto& [id, im] : m.images) reg.insert(im.name);
      for (const auto& n : rep.input_images)
        if (!reg.count(n)) rep.unregistered_images.push_back(n);
    }
  }
  rep.registered_images = best;
  if (best == 0)
    ThrowProcessing("sfm mapping: COLMAP registered no image of '{}' ({} verified pairs; the images do not overlap "
                    "enough). Log tail: {}", images_dir, rep.verified_pairs, FileTail(JoinPath(work_dir, "logs/mapper.log")));
  const double frac = double(best) / double(rep.input_images.size());
  std::string missing;
  for (size_t i = 0; i < rep.unregistered_images.size() && i < 10; ++i) missing += " " + rep.unregistered_images[i];
  if (frac < o.min_registered_fraction)
    ThrowProcessing("sfm mapping: COLMAP registered only {} of {} images ({:.0f} % < min_registered_fraction "
                    "{:.0f} %); not registered:{}", best, rep.input_images.size(), 100 * frac,
                    100 * o.min_registered_fraction, missing);
  if (!rep.unregistered_images.empty())
    LogWarning("sfm: {} of {} images not registered:{}", rep.unregistered_images.size(), rep.input_images.size(),
               missing);
  LogInfo("sfm: COLMAP registered {} of {} images, {} points, {} model(s); using {}", best, rep.input_images.size(),
          rep.points3d, rep.num_models, rep.model_dir);
  return rep;
}

}  // namespace rivermetry
