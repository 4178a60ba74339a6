#include "report/svg_plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace report {
namespace {

const char* kColours[] = {"#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#17becf"};
constexpr int kNumColours = sizeof kColours / sizeof kColours[0];

const char* Colour(int index) { return kColours[((index % kNumColours) + kNumColours) % kNumColours]; }

std::string Num(double v) {
  char buf[32];
  if (std::abs(v) < 1e7 && std::abs(v) >= 1 && v == std::floor(v)) {
    std::snprintf(buf, sizeof buf, "%.0f", v);
  } else if (v != 0 && (std::abs(v) >= 1e5 || std::abs(v) < 1e-3)) {
    std::snprintf(buf, sizeof buf, "%.1e", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.4g", v);
  }
  return buf;
}



void RenderChart(std::ostringstream& o, const Chart& ch, int x0, int y0, int width, int chart_height) {
  // The legend sits right of the plot: wide enough for its longest line (DejaVu Sans at 12 px is
  // about 7 px a character), at least 190 px.
  size_t longest = 0;
  for (const Band& b : ch.bands) longest = std::max(longest, b.name.size());
  for (const Series& s : ch.series) longest = std::max(longest, s.name.size());
  for (const HLine& h : ch.hlines) longest = std::max(longest, h.name.size());
  for (const std::string& n : ch.notes) longest = std::max(longest, n.size());
  const int left = 70, right = std::max(190, 50 + 7 * static_cast<int>(longest)), top = 30, bottom = 45;
  const int pw = width - left - right, ph = chart_height - top - bottom;
  double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
  bool log_y = ch.log_y;
  auto take = [&](double x, double y) {
    if (!std::isfinite(x) || !std::isfinite(y)) return;
    xmin = std::min(xmin, x);
    xmax = std::max(xmax, x);
    ymin = std::min(ymin, y);
    ymax = std::max(ymax, y);
  };
  for (const Series& s : ch.series) {
    for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) take(s.x[i], s.y[i]);
  }
  for (const Band& b : ch.bands) {
    for (size_t i = 0; i < b.x.size() && i < b.lo.size() && i < b.hi.size(); ++i) {
      take(b.x[i], b.lo[i]);
      take(b.x[i], b.hi[i]);
    }
  }
  if (!std::isfinite(xmin)) return;
  for (const HLine& h : ch.hlines) {
    if (std::isfinite(h.y)) {
      ymin = std::min(ymin, h.y);
      ymax = std::max(ymax, h.y);
    }
  }
  if (log_y && !(ymin > 0)) log_y = false;
  auto ty = [&](double v) { return log_y ? std::log10(v) : v; };
  double lo = ty(ymin), hi = ty(ymax);
  if (hi - lo < 1e-12) {
    lo -= 0.5;
    hi += 0.5;
  }
  const double pad = 0.05 * (hi - lo);
  lo -= pad;
  hi += pad;
  if (std::isfinite(ch.y_min) && std::isfinite(ch.y_max) && ch.y_max > ch.y_min && (!log_y || ch.y_min > 0)) {
    lo = ty(ch.y_min);
    hi = ty(ch.y_max);
  }
  if (xmax - xmin < 1e-12) {
    xmin -= 0.5;
    xmax += 0.5;
  }
  if (ch.equal_aspect && !log_y) {
    const double xpad = 0.05 * (xmax - xmin);
    xmin -= xpad;
    xmax += xpad;
    const double scale = std::max((xmax - xmin) / pw, (hi - lo) / ph);
    const double cx = 0.5 * (xmin + xmax), cy = 0.5 * (lo + hi);
    xmin = cx - 0.5 * scale * pw;
    xmax = cx + 0.5 * scale * pw;
    lo = cy - 0.5 * scale * ph;
    hi = cy + 0.5 * scale * ph;
  }
  const int L = x0 + left, T = y0 + top;
  auto px = [&](double x) { return L + (x - xmin) / (xmax - xmin) * pw; };
  auto py = [&](double y) { return T + (hi - ty(y)) / (hi - lo) * ph; };
  auto pt = [&](double x, double y) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%.1f,%.1f ", px(x), py(y));
    return std::string(buf);
  };
  o << "<text x=\"" << L << "\" y=\"" << y0 + 18 << "\" font-size=\"14\" font-weight=\"bold\">" << Esc(ch.title)
    << "</text>\n";
  for (double t : NiceTicks(xmin, xmax, std::max(3, pw / 70))) {
    const double x = px(t);
    o << "<line x1=\"" << x << "\" y1=\"" << T << "\" x2=\"" << x << "\" y2=\"" << T + ph
      << "\" stroke=\"#e4e4e4\"/><line x1=\"" << x << "\" y1=\"" << T + ph << "\" x2=\"" << x << "\" y2=\"" << T + ph + 5
      << "\" stroke=\"#444\"/><text x=\"" << x << "\" y=\"" << T + ph + 17 << "\" text-anchor=\"middle\">" << Num(t)
      << "</text>\n";
  }
  std::vector<double> yticks = NiceTicks(lo, hi, std::max(3, ph / 45));
  if (log_y && hi - lo >= 2) {  // whole decades on a log axis
    yticks.clear();
    const double step = std::max(1.0, std::ceil((hi - lo) / 6));
    for (double v = std::ceil(lo / step) * step; v <= hi; v += step) yticks.push_back(v);
  }
  for (double t : yticks) {
    const double y = T + (hi - t) / (hi - lo) * ph;
    o << "<line x1=\"" << L << "\" y1=\"" << y << "\" x2=\"" << L + pw << "\" y2=\"" << y
      << "\" stroke=\"#e4e4e4\"/><line x1=\"" << L - 5 << "\" y1=\"" << y << "\" x2=\"" << L << "\" y2=\"" << y
      << "\" stroke=\"#444\"/><text x=\"" << L - 8 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">"
      << Num(log_y ? std::pow(10.0, t) : t) << "</text>\n";
  }
  o << "<text x=\"" << L + pw / 2 << "\" y=\"" << y0 + chart_height - 10 << "\" text-anchor=\"middle\">"
    << Esc(ch.x_label) << "</text>\n";
  o << "<text transform=\"translate(" << x0 + 16 << "," << T + ph / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
    << Esc(ch.y_label + (log_y ? " (log)" : "")) << "</text>\n";
  o << "<svg x=\"" << L << "\" y=\"" << T << "\" width=\"" << pw << "\" height=\"" << ph << "\" viewBox=\"" << L << " "
    << T << " " << pw << " " << ph << "\" overflow=\"hidden\">\n";
  int legend = 0;
  auto legend_y = [&] { return T + 12 + 17 * legend++; };
  std::ostringstream lg;
  for (const Band& b : ch.bands) {
    const size_t n = std::min({b.x.size(), b.lo.size(), b.hi.size()});
    const char* colour = b.colour < 0 ? "#888" : Colour(b.colour);
    o << "<polygon fill=\"" << colour << "\" fill-opacity=\"" << b.opacity << "\" stroke=\"none\" points=\"";
    for (size_t i = 0; i < n; ++i) {
      if (std::isfinite(b.x[i]) && std::isfinite(b.hi[i]) && (!log_y || b.hi[i] > 0)) o << pt(b.x[i], b.hi[i]);
    }
    for (size_t i = n; i-- > 0;) {
      if (std::isfinite(b.x[i]) && std::isfinite(b.lo[i]) && (!log_y || b.lo[i] > 0)) o << pt(b.x[i], b.lo[i]);
    }
    o << "\"/>\n";
    if (!b.name.empty()) {
      const int ly = legend_y();
      lg << "<rect x=\"" << L + pw + 12 << "\" y=\"" << ly - 10 << "\" width=\"24\" height=\"10\" fill=\"" << colour
         << "\" fill-opacity=\"" << std::max(0.3, b.opacity) << "\"/><text x=\"" << L + pw + 42 << "\" y=\"" << ly
         << "\">" << Esc(b.name) << "</text>\n";
    }
  }
  for (const HLine& h : ch.hlines) {
    if (!std::isfinite(h.y) || (log_y && h.y <= 0)) continue;
    const double y = py(h.y);
    o << "<line x1=\"" << L << "\" y1=\"" << y << "\" x2=\"" << L + pw << "\" y2=\"" << y
      << "\" stroke=\"#555\" stroke-width=\"1\" stroke-dasharray=\"2,3\"/>\n";
  }
  for (size_t s = 0; s < ch.series.size(); ++s) {
    const Series& se = ch.series[s];
    const char* colour = Colour(se.colour < 0 ? static_cast<int>(s) : se.colour);
    // Thin very long series to about two points per pixel column.
    const size_t n = std::min(se.x.size(), se.y.size());
    const size_t stride = std::max<size_t>(1, n / static_cast<size_t>(2 * pw));
    o << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1.5\""
      << (se.dashed ? " stroke-dasharray=\"6,4\"" : "") << " points=\"";
    for (size_t i = 0; i < n; i += stride) {
      if (!std::isfinite(se.x[i]) || !std::isfinite(se.y[i]) || (log_y && se.y[i] <= 0)) continue;
      o << pt(se.x[i], se.y[i]);
    }
    o << "\"/>\n";
    const int ly = legend_y();
    lg << "<line x1=\"" << L + pw + 12 << "\" y1=\"" << ly - 4 << "\" x2=\"" << L + pw + 36 << "\" y2=\"" << ly - 4
       << "\" stroke=\"" << colour << "\" stroke-width=\"2\"" << (se.dashed ? " stroke-dasharray=\"6,4\"" : "")
       << "/><text x=\"" << L + pw + 42 << "\" y=\"" << ly << "\">" << Esc(se.name) << "</text>\n";
  }
  o << "</svg>\n";
  for (const HLine& h : ch.hlines) {
    if (!std::isfinite(h.y) || (log_y && h.y <= 0) || h.name.empty()) continue;
    const int ly = legend_y();
    lg << "<line x1=\"" << L + pw + 12 << "\" y1=\"" << ly - 4 << "\" x2=\"" << L + pw + 36 << "\" y2=\"" << ly - 4
       << "\" stroke=\"#555\" stroke-dasharray=\"2,3\"/><text x=\"" << L + pw + 42 << "\" y=\"" << ly << "\">"
       << Esc(h.name) << "</text>\n";
  }
  for (const std::string& n : ch.notes) {
    lg << "<text x=\"" << L + pw + 12 << "\" y=\"" << legend_y() << "\" fill=\"#444\">" << Esc(n) << "</text>\n";
  }
  o << "<rect x=\"" << L << "\" y=\"" << T << "\" width=\"" << pw << "\" height=\"" << ph
    << "\" fill=\"none\" stroke=\"#444\"/>\n"
    << lg.str();
}

std::string Open(int width, int height) {
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
       "fill=\"white\"/>\n";
  return o.str();
}


}  // namespace

std::string Esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '<') o += "&lt;";
    else if (c == '>') o += "&gt;";
    else if (c == '&') o += "&amp;";
    else o += c;
  }
  return o;
}


std::vector<double> NiceTicks(double lo, double hi, int n) {
  std::vector<double> t;
  const double span = hi - lo;
  if (!(span > 0) || n < 1) return {lo};
  const double raw = span / n;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  // A step that leaves fewer than two labelled ticks in the range (a span just over n steps that
  // straddles zero) says nothing about the scale: take the next finer nice step.
  for (int refine = 0; refine < 3; ++refine) {
    t.clear();
    for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) {
      t.push_back(std::abs(v) < 1e-12 * step ? 0 : v);
    }
    if (t.size() >= 2) break;
    const double lead = step / std::pow(10.0, std::floor(std::log10(step) + 1e-9));
    step *= lead >= 4.999 ? 0.4 : 0.5;  // 5 -> 2, 2 -> 1, 1 -> 0.5
  }
  return t;
}

std::string RenderSvg(const std::vector<Chart>& charts, int width, int chart_height) {
  return RenderSvgGrid(charts, 1, width, chart_height);
}

std::string RenderSvgGrid(const std::vector<Chart>& charts, int columns, int chart_width, int chart_height) {
  columns = std::max(1, columns);
  const int rows = (static_cast<int>(charts.size()) + columns - 1) / columns;
  const int width = std::min<int>(columns, static_cast<int>(charts.size())) * chart_width;
  std::ostringstream o;
  o << Open(std::max(width, chart_width), rows * chart_height);
  for (size_t c = 0; c < charts.size(); ++c) {
    RenderChart(o, charts[c], static_cast<int>(c % columns) * chart_width, static_cast<int>(c / columns) * chart_height,
                chart_width, chart_height);
  }
  o << "</svg>\n";
  return o.str();
}

void WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) throw std::invalid_argument("cannot write '" + path + "'");
  out << text;
}

void PrintOrWrite(const std::string& text, const std::string& path, const std::string& what) {
  if (path.empty()) {
    std::fputs(text.c_str(), stdout);
    return;
  }
  WriteTextFile(path, text);
  std::fprintf(stderr, "%s written to %s\n", what.c_str(), path.c_str());
}

}  // namespace report
