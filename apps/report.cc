#include "apps/report.h"

#include <ctime>

#include "core/file_util.h"
#include "core/svg_plot.h"

namespace rivermetry {

std::string Base64Encode(const std::string& in) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8) | uint8_t(in[i + 2]);
    out += k[(v >> 18) & 63]; out += k[(v >> 12) & 63]; out += k[(v >> 6) & 63]; out += k[v & 63];
  }
  if (i + 1 == in.size()) {
    const uint32_t v = uint8_t(in[i]) << 16;
    out += k[(v >> 18) & 63]; out += k[(v >> 12) & 63]; out += "==";
  } else if (i + 2 == in.size()) {
    const uint32_t v = (uint8_t(in[i]) << 16) | (uint8_t(in[i + 1]) << 8);
    out += k[(v >> 18) & 63]; out += k[(v >> 12) & 63]; out += k[(v >> 6) & 63]; out += '=';
  }
  return out;
}

namespace {
bool EndsWith(const std::string& s, const std::string& e) {
  return s.size() >= e.size() && s.compare(s.size() - e.size(), e.size(), e) == 0;
}

std::string Figure(const ReportFigure& f) {
  std::string body;
  if (!FileExists(f.path)) {
    body = "<p class=\"missing\">figure not produced: " + XmlEscape(f.path) + "</p>";
  } else if (EndsWith(f.path, ".svg")) {
    std::string svg = ReadFileToString(f.path, 64 << 20);
    const size_t p = svg.find("<svg");
    body = p == std::string::npos ? "" : svg.substr(p);
  } else {
    const std::string mime = EndsWith(f.path, ".png") ? "image/png" : "image/jpeg";
    body = "<img alt=\"" + XmlEscape(f.caption) + "\" src=\"data:" + mime + ";base64," +
           Base64Encode(ReadFileToString(f.path, 256 << 20)) + "\">";
  }
  return "<figure>" + body + "<figcaption>" + XmlEscape(f.caption) + "</figcaption></figure>\n";
}
}  // namespace

std::string Report::RenderHtml() const {
  std::string h =
      "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n<title>" + XmlEscape(title) +
      "</title>\n<style>\n"
      "body{font-family:system-ui,-apple-system,'Segoe UI',sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;"
      "color:#222;line-height:1.45}\nh1{font-size:1.7em;margin-bottom:.2em}\nh2{border-bottom:2px solid #2a6f97;"
      "padding-bottom:.2em;margin-top:2em;color:#1d4e6b}\n.sub{color:#555;margin-top:0}\n"
      "table{border-collapse:collapse;margin:1em 0;font-size:.92em}\ncaption{text-align:left;font-weight:600;"
      "padding:.3em 0}\nth,td{border:1px solid #ccc;padding:.3em .6em;text-align:right}\nth{background:#eef4f8}\n"
      "td:first-child,th:first-child{text-align:left}\nfigure{margin:1em 0}\nfigure img,figure svg{max-width:100%;"
      "height:auto;border:1px solid #ddd}\nfigcaption{color:#555;font-size:.9em}\npre{background:#f6f6f6;padding:.8em;"
      "overflow-x:auto;font-size:.8em;max-height:30em}\n.tw{overflow-x:auto}\n.missing{color:#b00}\nnav a{margin-right:1em}\n</style>"
      "</head><body>\n";
  h += "<h1>" + XmlEscape(title) + "</h1>\n<p class=\"sub\">" + XmlEscape(subtitle) + "</p>\n<nav>";
  for (size_t i = 0; i < sections.size(); ++i)
    h += "<a href=\"#s" + std::to_string(i) + "\">" + XmlEscape(sections[i].title) + "</a>";
  h += "</nav>\n";
  for (size_t i = 0; i < sections.size(); ++i) {
    const auto& s = sections[i];
    h += "<section id=\"s" + std::to_string(i) + "\"><h2>" + XmlEscape(s.title) + "</h2>\n";
    for (const auto& p : s.paragraphs) h += "<p>" + XmlEscape(p) + "</p>\n";
    for (const auto& t : s.tables) {
      h += "<div class=\"tw\"><table><caption>" + XmlEscape(t.caption) + "</caption><tr>";
      for (const auto& c : t.header) h += "<th>" + XmlEscape(c) + "</th>";
      h += "</tr>\n";
      for (const auto& r : t.rows) {
        h += "<tr>";
        for (const auto& c : r) h += "<td>" + XmlEscape(c) + "</td>";
        h += "</tr>\n";
      }
      h += "</table></div>\n";
    }
    if (!s.links.empty()) {
      h += "<ul class=\"links\">\n";
      for (const auto& [text, href] : s.links)
        h += "<li><a href=\"" + XmlEscape(href) + "\">" + XmlEscape(text) + "</a></li>\n";
      h += "</ul>\n";
    }
    for (const auto& f : s.figures) h += Figure(f);
    if (!s.preformatted.empty()) h += "<pre>" + XmlEscape(s.preformatted) + "</pre>\n";
    h += "</section>\n";
  }
  h += "</body></html>\n";
  return h;
}

void Report::Write(const std::string& path) const { WriteFileAtomic(path, RenderHtml()); }

}  // namespace rivermetry
