// File helpers: atomic outputs (write to a temporary name, then rename), bounded reads, directories.
#pragma once

#include <cstdint>
#include <string>

namespace rivermetry {

// An output file that only appears under its final name when Commit() is called; if the object is
// destroyed without Commit() (an exception, a crash of the stage) the temporary file is removed, so a
// partial output never looks complete.
class AtomicFile {
 public:
  explicit AtomicFile(std::string final_path);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  const std::string& temp_path() const { return temp_path_; }
  const std::string& final_path() const { return final_path_; }
  void Commit();  // renames temp -> final; throws ProcessingError on failure

 private:
  std::string final_path_;
  std::string temp_path_;
  bool committed_ = false;
};

void WriteFileAtomic(const std::string& path, const std::string& content);
// Whole file into a string; throws InputError naming the file if missing/unreadable or larger than max_bytes.
std::string ReadFileToString(const std::string& path, uint64_t max_bytes = uint64_t(1) << 30);
// Throws InputError "<path>: no such file" / "is a directory" / "cannot be read".
void RequireReadableFile(const std::string& path);
uint64_t FileSizeBytes(const std::string& path);
// Creates the directory and its parents; throws InputError when that is impossible.
void EnsureDirectory(const std::string& path);
bool FileExists(const std::string& path);
std::string JoinPath(const std::string& a, const std::string& b);

}  // namespace rivermetry
