#include "core/file_util.h"

#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "core/error.h"

namespace fs = std::filesystem;

namespace rivermetry {

AtomicFile::AtomicFile(std::string final_path) : final_path_(std::move(final_path)) {
  static thread_local std::mt19937_64 rng(std::random_device{}() ^ static_cast<uint64_t>(getpid()));
  const fs::path p(final_path_);
  if (p.has_parent_path()) EnsureDirectory(p.parent_path().string());
  temp_path_ = (p.parent_path() / fmt::format(".{}.tmp{:08x}{}", p.filename().string(),
                                              static_cast<uint32_t>(rng()), p.extension().string()))
                   .string();
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_path_, ec);
  }
}

void AtomicFile::Commit() {
  std::error_code ec;
  fs::rename(temp_path_, final_path_, ec);
  if (ec) ThrowProcessing("{}: cannot rename temporary output into place: {}", final_path_, ec.message());
  committed_ = true;
}

void WriteFileAtomic(const std::string& path, const std::string& content) {
  AtomicFile f(path);
  {
    std::ofstream out(f.temp_path(), std::ios::binary);
    if (!out) ThrowInput("{}: cannot open for writing ({})", path, std::strerror(errno));
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out) ThrowProcessing("{}: write failed ({})", path, std::strerror(errno));
  }
  f.Commit();
}

void RequireReadableFile(const std::string& path) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) ThrowInput("{}: no such file", path);
  if (fs::is_directory(st)) ThrowInput("{}: is a directory, expected a file", path);
  std::ifstream in(path, std::ios::binary);
  if (!in) ThrowInput("{}: cannot be read ({})", path, std::strerror(errno));
}

uint64_t FileSizeBytes(const std::string& path) {
  RequireReadableFile(path);
  std::error_code ec;
  const auto n = fs::file_size(path, ec);
  if (ec) ThrowInput("{}: cannot determine size: {}", path, ec.message());
  return n;
}

std::string ReadFileToString(const std::string& path, uint64_t max_bytes) {
  const uint64_t n = FileSizeBytes(path);
  if (n > max_bytes) ThrowInput("{}: file is {} bytes, more than the limit of {} bytes", path, n, max_bytes);
  std::ifstream in(path, std::ios::binary);
  std::string s(n, '\0');
  in.read(s.data(), static_cast<std::streamsize>(n));
  if (static_cast<uint64_t>(in.gcount()) != n) ThrowInput("{}: short read", path);
  return s;
}

void EnsureDirectory(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec || !fs::is_directory(path)) ThrowInput("{}: cannot create directory ({})", path, ec.message());
}

bool FileExists(const std::string& path) {
  std::error_code ec;
  return fs::exists(path, ec);
}

std::string JoinPath(const std::string& a, const std::string& b) { return (fs::path(a) / b).string(); }

}  // namespace rivermetry
