// A small SVG chart writer for profiles, velocity distributions and plan views. Self-contained SVG
// that browsers, Inkscape and the HTML report show directly.
#pragma once

#include <string>
#include <vector>

namespace rivermetry {

class SvgPlot {
 public:
  SvgPlot(std::string title, std::string x_label, std::string y_label);
  // Equal scale on both axes (plan views).
  void SetEqualAspect(bool on) { equal_aspect_ = on; }
  void AddLine(const std::vector<double>& x, const std::vector<double>& y, const std::string& color,
               double width_px = 1.5, const std::string& legend = "", bool dashed = false);
  void AddPoints(const std::vector<double>& x, const std::vector<double>& y, const std::string& color,
                 double radius_px = 2.5, const std::string& legend = "");
  // Filled polygon (e.g. the wetted area); opacity 0..1.
  void AddPolygon(const std::vector<double>& x, const std::vector<double>& y, const std::string& fill,
                  double opacity = 0.5, const std::string& legend = "");
  // Arrows from (x, y) by (dx, dy) in data units (velocity vectors).
  void AddArrows(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& dx,
                 const std::vector<double>& dy, const std::string& color);
  // Arrows coloured by `value` (viridis, from the 2nd to the 98th percentile of the values: a few outliers do
  // not flatten the scale), with a colour bar labelled `value_label` at the right of the plot.
  void AddArrows(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& dx,
                 const std::vector<double>& dy, const std::vector<double>& value, const std::string& value_label);
  void AddText(double x, double y, const std::string& text, const std::string& color = "#333");
  // A raster under everything else (e.g. a hillshade), stretched over [x0, x1] x [y0, y1] in data units;
  // `href` is a data URI ("data:image/png;base64,...") or a path. It does not widen the plot's extent.
  void AddImage(const std::string& href, double x0, double y0, double x1, double y1, double opacity = 1.0);
  // Bars from 0 to y at x with the given width in data units.
  void AddBars(const std::vector<double>& x, const std::vector<double>& y, double bar_width, const std::string& fill,
               const std::string& legend = "");
  std::string Render(int width_px = 900, int height_px = 500) const;
  void Save(const std::string& path, int width_px = 900, int height_px = 500) const;

 private:
  struct Item {
    enum Kind { kLine, kPoints, kPolygon, kArrows, kText, kBars, kImage } kind;
    std::vector<double> x, y, dx, dy;
    std::string color, legend, text;
    double size = 1, opacity = 1;
    bool dashed = false;
    std::vector<double> value;  // kArrows: per-arrow colour values (empty: `color`); `text` names them
  };
  std::string title_, x_label_, y_label_;
  bool equal_aspect_ = false;
  std::vector<Item> items_;
};

// The viridis colour map at t in [0, 1] (clamped) as "#rrggbb" (9 stops of matplotlib's table, linear between).
std::string ViridisColor(double t);

// Escapes &, <, > and quotes for XML/HTML text.
std::string XmlEscape(const std::string& s);

}  // namespace rivermetry
