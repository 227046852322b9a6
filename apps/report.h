// The run report: one self-contained HTML page (SVG figures inlined, PNG/JPEG figures base64-embedded),
// readable offline and printable, built from sections of text, tables and figures.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "core/config.h"

namespace rivermetry {

struct ReportTable {
  std::string caption;
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

struct ReportFigure {
  std::string path;     // .svg, .png or .jpg file
  std::string caption;
};

struct ReportSection {
  std::string title;
  std::vector<std::string> paragraphs;  // plain text (escaped)
  std::vector<ReportTable> tables;
  std::vector<ReportFigure> figures;    // missing files are listed as missing, never silently dropped
  std::string preformatted;             // e.g. options JSON
  std::vector<std::pair<std::string, std::string>> links;  // (text, href relative to the report), listed after the tables
};

struct Report {
  std::string title;
  std::string subtitle;
  std::vector<ReportSection> sections;
  std::string RenderHtml() const;
  void Write(const std::string& path) const;
};

std::string Base64Encode(const std::string& bytes);

}  // namespace rivermetry
