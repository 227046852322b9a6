#include "core/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include "core/file_util.h"

namespace rivermetry {

std::string XmlEscape(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

SvgPlot::SvgPlot(std::string t, std::string xl, std::string yl)
    : title_(std::move(t)), x_label_(std::move(xl)), y_label_(std::move(yl)) {}

void SvgPlot::AddLine(const std::vector<double>& x, const std::vector<double>& y, const std::string& c, double w,
                      const std::string& legend, bool dashed) {
  Item it{Item::kLine, x, y, {}, {}, c, legend, "", w, 1, dashed};
  items_.push_back(it);
}
void SvgPlot::AddPoints(const std::vector<double>& x, const std::vector<double>& y, const std::string& c, double r,
                        const std::string& legend) {
  items_.push_back(Item{Item::kPoints, x, y, {}, {}, c, legend, "", r, 1, false});
}
void SvgPlot::AddPolygon(const std::vector<double>& x, const std::vector<double>& y, const std::string& f, double op,
                         const std::string& legend) {
  items_.push_back(Item{Item::kPolygon, x, y, {}, {}, f, legend, "", 1, op, false});
}
void SvgPlot::AddArrows(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& dx,
                        const std::vector<double>& dy, const std::string& c) {
  items_.push_back(Item{Item::kArrows, x, y, dx, dy, c, "", "", 1.2, 1, false});
}
void SvgPlot::AddArrows(const std::vector<double>& x, const std::vector<double>& y, const std::vector<double>& dx,
                        const std::vector<double>& dy, const std::vector<double>& value, const std::string& label) {
  Item it{Item::kArrows, x, y, dx, dy, "#1f77b4", "", label, 1.2, 1, false};
  it.value = value;
  items_.push_back(std::move(it));
}
void SvgPlot::AddImage(const std::string& href, double x0, double y0, double x1, double y1, double opacity) {
  items_.insert(items_.begin(), Item{Item::kImage, {x0, x1}, {y0, y1}, {}, {}, "", "", href, 1, opacity, false});
}
void SvgPlot::AddText(double x, double y, const std::string& t, const std::string& c) {
  items_.push_back(Item{Item::kText, {x}, {y}, {}, {}, c, "", t, 12, 1, false});
}
void SvgPlot::AddBars(const std::vector<double>& x, const std::vector<double>& y, double w, const std::string& f,
                      const std::string& legend) {
  items_.push_back(Item{Item::kBars, x, y, {}, {}, f, legend, "", w, 0.8, false});
}

std::string ViridisColor(double t) {
  static const double stops[9][3] = {{68, 1, 84},    {71, 44, 122},  {59, 81, 139},  {44, 113, 142}, {33, 144, 141},
                                     {39, 173, 129}, {92, 200, 99},  {170, 220, 50}, {253, 231, 37}};
  t = std::isfinite(t) ? std::clamp(t, 0.0, 1.0) : 0.0;
  const double f = t * 8;
  const int i = std::min(7, int(f));
  const double w = f - i;
  int c[3];
  for (int k = 0; k < 3; ++k) c[k] = int(std::lround((1 - w) * stops[i][k] + w * stops[i + 1][k]));
  return fmt::format("#{:02x}{:02x}{:02x}", c[0], c[1], c[2]);
}

namespace {
// The value at fraction q of the finite values (0 when none).
double FiniteQuantile(std::vector<double> v, double q) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double a) { return !std::isfinite(a); }), v.end());
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[size_t(std::lround(q * double(v.size() - 1)))];
}

double NiceStep(double range, int target) {
  const double raw = range / std::max(1, target);
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * mag >= raw) return m * mag;
  return 10 * mag;
}
}  // namespace

std::string SvgPlot::Render(int W, int H) const {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  auto grow = [&](double x, double y) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    x0 = std::min(x0, x); x1 = std::max(x1, x); y0 = std::min(y0, y); y1 = std::max(y1, y);
  };
  for (const auto& it : items_) {
    for (size_t i = 0; i < it.x.size() && i < it.y.size(); ++i) {
      if (it.kind == Item::kImage) break;
      grow(it.x[i], it.y[i]);
      if (it.kind == Item::kArrows) grow(it.x[i] + it.dx[i], it.y[i] + it.dy[i]);
      if (it.kind == Item::kBars) grow(it.x[i], 0.0);
    }
  }
  if (!std::isfinite(x0)) { x0 = 0; x1 = 1; y0 = 0; y1 = 1; }
  if (x1 - x0 < 1e-12) { x0 -= 0.5; x1 += 0.5; }
  if (y1 - y0 < 1e-12) { y0 -= 0.5; y1 += 0.5; }
  const double padx = 0.03 * (x1 - x0), pady = 0.06 * (y1 - y0);
  x0 -= padx; x1 += padx; y0 -= pady; y1 += pady;
  // A colour bar (the first coloured arrows' scale) needs room at the right.
  const Item* coloured = nullptr;
  for (const auto& it : items_)
    if (it.kind == Item::kArrows && !it.value.empty()) {
      coloured = &it;
      break;
    }
  double v_lo = 0, v_hi = 1;
  if (coloured) {
    v_lo = FiniteQuantile(coloured->value, 0.02);
    v_hi = FiniteQuantile(coloured->value, 0.98);
    if (!(v_hi > v_lo)) v_hi = v_lo + 1;
  }
  const double L = 85, R = coloured ? 95 : 20, T = 40, B = 55;  // room for 7-digit northings
  double pw = W - L - R, ph = H - T - B;
  if (equal_aspect_) {
    const double sx = pw / (x1 - x0), sy = ph / (y1 - y0);
    if (sx > sy) { const double c = 0.5 * (x0 + x1), h = 0.5 * pw / sy; x0 = c - h; x1 = c + h; }
    else { const double c = 0.5 * (y0 + y1), h = 0.5 * ph / sx; y0 = c - h; y1 = c + h; }
  }
  auto X = [&](double x) { return L + (x - x0) / (x1 - x0) * pw; };
  auto Y = [&](double y) { return T + (y1 - y) / (y1 - y0) * ph; };
  std::string s = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" viewBox=\"0 0 {} {}\" "
      "font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n",
      W, H, W, H);
  s += fmt::format("<text x=\"{}\" y=\"22\" font-size=\"15\" font-weight=\"bold\">{}</text>\n", L, XmlEscape(title_));
  // grid and ticks
  const double sxs = NiceStep(x1 - x0, 8), sys = NiceStep(y1 - y0, 6);
  for (double gx = std::ceil(x0 / sxs) * sxs; gx <= x1; gx += sxs) {
    s += fmt::format("<line x1=\"{:.1f}\" y1=\"{}\" x2=\"{:.1f}\" y2=\"{}\" stroke=\"#e5e5e5\"/>", X(gx), T, X(gx), T + ph);
    s += fmt::format("<text x=\"{:.1f}\" y=\"{}\" text-anchor=\"middle\">{:.10g}</text>\n", X(gx), T + ph + 16,
                     std::abs(gx) < 1e-9 * sxs ? 0.0 : gx);
  }
  for (double gy = std::ceil(y0 / sys) * sys; gy <= y1; gy += sys) {
    s += fmt::format("<line x1=\"{}\" y1=\"{:.1f}\" x2=\"{}\" y2=\"{:.1f}\" stroke=\"#e5e5e5\"/>", L, Y(gy), L + pw, Y(gy));
    s += fmt::format("<text x=\"{}\" y=\"{:.1f}\" text-anchor=\"end\">{:.10g}</text>\n", L - 6, Y(gy) + 4,
                     std::abs(gy) < 1e-9 * sys ? 0.0 : gy);
  }
  s += fmt::format("<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#444\"/>\n", L, T, pw, ph);
  s += fmt::format("<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>\n", L + pw / 2, H - 12, XmlEscape(x_label_));
  s += fmt::format("<text transform=\"translate(16,{}) rotate(-90)\" text-anchor=\"middle\">{}</text>\n", T + ph / 2,
                   XmlEscape(y_label_));
  s += fmt::format("<clipPath id=\"pa\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath><g clip-path=\"url(#pa)\">\n", L, T, pw, ph);
  for (const auto& it : items_) {
    const size_t n = std::min(it.x.size(), it.y.size());
    switch (it.kind) {
      case Item::kLine:
      case Item::kPolygon: {
        std::string pts;
        for (size_t i = 0; i < n; ++i) {
          if (!std::isfinite(it.x[i]) || !std::isfinite(it.y[i])) continue;
          pts += fmt::format("{:.1f},{:.1f} ", X(it.x[i]), Y(it.y[i]));
        }
        if (it.kind == Item::kLine)
          s += fmt::format("<polyline points=\"{}\" fill=\"none\" stroke=\"{}\" stroke-width=\"{}\"{}/>\n", pts, it.color,
                           it.size, it.dashed ? " stroke-dasharray=\"6,4\"" : "");
        else
          s += fmt::format("<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"{}\" stroke=\"none\"/>\n", pts, it.color, it.opacity);
        break;
      }
      case Item::kPoints:
        for (size_t i = 0; i < n; ++i)
          if (std::isfinite(it.x[i]) && std::isfinite(it.y[i]))
            s += fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"{}\" fill=\"{}\"/>", X(it.x[i]), Y(it.y[i]), it.size, it.color);
        s += "\n";
        break;
      case Item::kArrows:
        for (size_t i = 0; i < n; ++i) {
          const double ax = X(it.x[i]), ay = Y(it.y[i]), bx = X(it.x[i] + it.dx[i]), by = Y(it.y[i] + it.dy[i]);
          const double ang = std::atan2(by - ay, bx - ax);
          const std::string color =
              i < it.value.size() ? ViridisColor((it.value[i] - v_lo) / (v_hi - v_lo)) : it.color;
          s += fmt::format("<line x1=\"{:.1f}\" y1=\"{:.1f}\" x2=\"{:.1f}\" y2=\"{:.1f}\" stroke=\"{}\" stroke-width=\"1.2\"/>", ax, ay, bx, by, color);
          s += fmt::format("<polygon points=\"{:.1f},{:.1f} {:.1f},{:.1f} {:.1f},{:.1f}\" fill=\"{}\"/>", bx, by,
                           bx - 5 * std::cos(ang - 0.4), by - 5 * std::sin(ang - 0.4), bx - 5 * std::cos(ang + 0.4),
                           by - 5 * std::sin(ang + 0.4), color);
        }
        s += "\n";
        break;
      case Item::kImage:
        s += fmt::format("<image x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" "
                         "preserveAspectRatio=\"none\" opacity=\"{}\" href=\"{}\"/>\n",
                         X(it.x[0]), Y(it.y[1]), X(it.x[1]) - X(it.x[0]), Y(it.y[0]) - Y(it.y[1]), it.opacity,
                         XmlEscape(it.text));
        break;
      case Item::kText:
        s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\" fill=\"{}\">{}</text>\n", X(it.x[0]), Y(it.y[0]), it.color, XmlEscape(it.text));
        break;
      case Item::kBars:
        for (size_t i = 0; i < n; ++i) {
          const double xa = X(it.x[i] - it.size / 2), xb = X(it.x[i] + it.size / 2);
          const double ya = Y(std::max(0.0, it.y[i])), yb = Y(std::min(0.0, it.y[i]));
          s += fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{:.1f}\" height=\"{:.1f}\" fill=\"{}\" fill-opacity=\"{}\"/>",
                           xa, ya, std::max(0.5, xb - xa), std::max(0.0, yb - ya), it.color, it.opacity);
        }
        s += "\n";
        break;
    }
  }
  s += "</g>\n";
  // legend: inside the plot's top right corner, as wide as its longest entry (about 7 px per character)
  size_t longest = 0;
  for (const auto& it : items_) longest = std::max(longest, it.legend.size());
  const double lx = L + pw - 28 - 7.0 * double(longest);
  double ly = T + 14;
  for (const auto& it : items_) {
    if (it.legend.empty()) continue;
    s += fmt::format("<rect x=\"{:.1f}\" y=\"{}\" width=\"14\" height=\"4\" fill=\"{}\"/><text x=\"{:.1f}\" y=\"{}\">{}</text>\n",
                     lx, ly - 4, it.color, lx + 20, ly, XmlEscape(it.legend));
    ly += 16;
  }
  // colour bar: 20 steps from v_lo (bottom) to v_hi (top), 5 labels, the value's name above
  if (coloured) {
    const double bx = L + pw + 14, bw = 14, bh = std::min(ph, 260.0), by0 = T + 20;
    for (int k = 0; k < 20; ++k)
      s += fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"{}\" height=\"{:.1f}\" fill=\"{}\"/>", bx,
                       by0 + bh * (19 - k) / 20.0, bw, bh / 20.0 + 0.5, ViridisColor((k + 0.5) / 20.0));
    for (int k = 0; k <= 4; ++k)
      s += fmt::format("<text x=\"{:.1f}\" y=\"{:.1f}\">{:.3g}</text>", bx + bw + 4, by0 + bh * (4 - k) / 4.0 + 4,
                       v_lo + (v_hi - v_lo) * k / 4.0);
    s += fmt::format("\n<text x=\"{:.1f}\" y=\"{:.1f}\" font-size=\"11\">{}</text>\n", bx - 4, by0 - 8,
                     XmlEscape(coloured->text));
  }
  s += "</svg>\n";
  return s;
}

void SvgPlot::Save(const std::string& path, int w, int h) const { WriteFileAtomic(path, Render(w, h)); }

}  // namespace rivermetry
