#include "core/config.h"

#include <cerrno>
#include <cmath>
#include <cstdlib>

#include "core/file_util.h"

namespace rivermetry {

double ParseDouble(const std::string& text, const std::string& what) {
  const char* b = text.c_str();
  while (*b == ' ' || *b == '\t') ++b;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(b, &end);
  while (end && (*end == ' ' || *end == '\t' || *end == '\r')) ++end;
  if (end == b || (end && *end != '\0') || errno == ERANGE)
    ThrowInput("{}: '{}' is not a number", what, text);
  if (!std::isfinite(v)) ThrowInput("{}: '{}' is not finite", what, text);
  return v;
}

int64_t ParseInt(const std::string& text, const std::string& what) {
  const char* b = text.c_str();
  while (*b == ' ' || *b == '\t') ++b;
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(b, &end, 10);
  while (end && (*end == ' ' || *end == '\t' || *end == '\r')) ++end;
  if (end == b || (end && *end != '\0') || errno == ERANGE)
    ThrowInput("{}: '{}' is not an integer", what, text);
  return v;
}

YAML::Node LoadYamlFile(const std::string& path) {
  const std::string text = ReadFileToString(path, uint64_t(64) << 20);
  try {
    return YAML::Load(text);
  } catch (const YAML::ParserException& e) {
    ThrowInput("{}:{}:{}: YAML syntax error: {}", path, e.mark.line + 1, e.mark.column + 1, e.msg);
  } catch (const YAML::Exception& e) {
    ThrowInput("{}: YAML error: {}", path, e.what());
  }
}

void YamlReader::RejectUnknownKeys(const std::vector<std::string>& known) const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    if (!kv.first.IsScalar())
      ThrowInput("{}:{}: a key of {} is not a plain name (a YAML complex key?)", file_, kv.first.Mark().line + 1,
                 prefix_.empty() ? std::string("the document") : "'" + prefix_ + "'");
    const std::string k = kv.first.Scalar();
    bool ok = false;
    for (const auto& n : known) ok = ok || n == k;
    if (!ok) {
      std::string list;
      for (const auto& n : known) list += (list.empty() ? "" : ", ") + n;
      ThrowInput("{}:{}: unknown key '{}' (known: {})", file_, kv.first.Mark().line + 1, Full(k), list);
    }
  }
}

Json LoadJsonFile(const std::string& path, uint64_t max_bytes) {
  const std::string text = ReadFileToString(path, max_bytes);
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    ThrowInput("{}: JSON syntax error at byte {}: {}", path, e.byte, e.what());
  } catch (const Json::exception& e) {  // e.g. out_of_range 406: a number literal that overflows a double
    ThrowInput("{}: JSON error: {}", path, e.what());
  }
}

void WriteJsonFile(const std::string& path, const Json& j) { WriteFileAtomic(path, j.dump(2) + "\n"); }

void WriteEffectiveOptions(const std::string& dir, const std::string& command, const Json& options) {
  Json j;
  j["rivermetry_version"] = RIVERMETRY_VERSION;
  j["command"] = command;
  j["options"] = options;
  WriteJsonFile(JoinPath(dir, "options.json"), j);
}

}  // namespace rivermetry
