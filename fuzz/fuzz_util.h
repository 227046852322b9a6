// Shared helpers of the libFuzzer targets.
//
// A reader passes a fuzz input when it returns normally or throws rivermetry::InputError (a clear one-line
// error). Any other exception (std::out_of_range, YAML::Exception, nlohmann::json::exception, cv::Exception,
// std::bad_alloc, ProcessingError from an internal RM_CHECK, ...) is a hardening gap: the target aborts so
// libFuzzer records the input as a crash. ASan/UBSan reports, leaks, timeouts and -rss_limit_mb catch the rest.
#pragma once

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <string>
#include <typeinfo>

#include <unistd.h>

#include "core/error.h"

namespace rivermetry::fuzz {

template <typename F>
void ExpectInputErrorOnly(const char* reader, F&& f) {
  try {
    f();
  } catch (const InputError&) {
    // the expected outcome for bad input
  } catch (const std::exception& e) {
    std::fprintf(stderr, "FUZZ FINDING: %s threw %s (not InputError): %s\n", reader, typeid(e).name(), e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "FUZZ FINDING: %s threw a non-std exception\n", reader);
    std::abort();
  }
}

// Path of a per-process scratch file for readers that only take paths (overwritten on every input).
inline std::string ScratchPath(const std::string& suffix) {
  const char* dir = std::getenv("TMPDIR");
  return std::string(dir && *dir ? dir : "/tmp") + "/rivermetry_fuzz_" + std::to_string(::getpid()) + suffix;
}

inline std::string WriteScratch(const std::string& suffix, const uint8_t* data, size_t size) {
  const std::string path = ScratchPath(suffix);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), std::streamsize(size));
  return path;
}

}  // namespace rivermetry::fuzz
