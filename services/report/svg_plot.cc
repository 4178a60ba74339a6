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

std::string Num(double v) {
  char buf[32];
  if (v != 0 && (std::abs(v) >= 1e5 || std::abs(v) < 1e-3)) {
    std::snprintf(buf, sizeof buf, "%.1e", v);
  } else {
    std::snprintf(buf, sizeof buf, "%.4g", v);
  }
  return buf;
}

// Up to about n "nice" tick values covering [lo, hi].
std::vector<double> Ticks(double lo, double hi, int n) {
  std::vector<double> t;
  const double span = hi - lo;
  if (!(span > 0)) return {lo};
  const double raw = span / n;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  double step = mag;
  for (double m : {1.0, 2.0, 5.0, 10.0}) {
    if (m * mag >= raw) {
      step = m * mag;
      break;
    }
  }
  for (double v = std::ceil(lo / step) * step; v <= hi + 1e-9 * span; v += step) t.push_back(std::abs(v) < 1e-12 * step ? 0 : v);
  return t;
}

}  // namespace

std::string RenderSvg(const std::vector<Chart>& charts, int width, int chart_height) {
  const int left = 80, right = 170, top = 30, bottom = 45;
  const int height = static_cast<int>(charts.size()) * chart_height;
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n";
  for (size_t c = 0; c < charts.size(); ++c) {
    const Chart& ch = charts[c];
    const int y0 = static_cast<int>(c) * chart_height;
    const int pw = width - left - right, ph = chart_height - top - bottom;
    double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
    bool log_y = ch.log_y;
    for (const Series& s : ch.series) {
      for (size_t i = 0; i < s.x.size() && i < s.y.size(); ++i) {
        if (!std::isfinite(s.x[i]) || !std::isfinite(s.y[i])) continue;
        xmin = std::min(xmin, s.x[i]);
        xmax = std::max(xmax, s.x[i]);
        ymin = std::min(ymin, s.y[i]);
        ymax = std::max(ymax, s.y[i]);
      }
    }
    if (!std::isfinite(xmin)) continue;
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
    if (xmax - xmin < 1e-12) xmax = xmin + 1;
    auto px = [&](double x) { return left + (x - xmin) / (xmax - xmin) * pw; };
    auto py = [&](double y) { return y0 + top + (hi - ty(y)) / (hi - lo) * ph; };
    o << "<text x=\"" << left << "\" y=\"" << y0 + 18 << "\" font-size=\"14\" font-weight=\"bold\">" << Esc(ch.title)
      << "</text>\n";
    o << "<rect x=\"" << left << "\" y=\"" << y0 + top << "\" width=\"" << pw << "\" height=\"" << ph
      << "\" fill=\"none\" stroke=\"#444\"/>\n";
    for (double t : Ticks(xmin, xmax, 8)) {
      const double x = px(t);
      o << "<line x1=\"" << x << "\" y1=\"" << y0 + top << "\" x2=\"" << x << "\" y2=\"" << y0 + top + ph
        << "\" stroke=\"#ddd\"/><text x=\"" << x << "\" y=\"" << y0 + top + ph + 15 << "\" text-anchor=\"middle\">"
        << Num(t) << "</text>\n";
    }
    std::vector<double> yticks = Ticks(lo, hi, 5);
    if (log_y && hi - lo >= 2) {  // whole decades on a log axis
      yticks.clear();
      const double step = std::max(1.0, std::ceil((hi - lo) / 6));
      for (double v = std::ceil(lo / step) * step; v <= hi; v += step) yticks.push_back(v);
    }
    for (double t : yticks) {
      const double y = y0 + top + (hi - t) / (hi - lo) * ph;
      o << "<line x1=\"" << left << "\" y1=\"" << y << "\" x2=\"" << left + pw << "\" y2=\"" << y
        << "\" stroke=\"#ddd\"/><text x=\"" << left - 6 << "\" y=\"" << y + 4 << "\" text-anchor=\"end\">"
        << Num(log_y ? std::pow(10.0, t) : t) << "</text>\n";
    }
    o << "<text x=\"" << left + pw / 2 << "\" y=\"" << y0 + chart_height - 8 << "\" text-anchor=\"middle\">"
      << Esc(ch.x_label) << "</text>\n";
    o << "<text transform=\"translate(16," << y0 + top + ph / 2 << ") rotate(-90)\" text-anchor=\"middle\">"
      << Esc(ch.y_label + (log_y ? " (log)" : "")) << "</text>\n";
    for (size_t s = 0; s < ch.series.size(); ++s) {
      const Series& se = ch.series[s];
      const char* colour = kColours[s % (sizeof kColours / sizeof kColours[0])];
      // Thin very long series to about two points per pixel column.
      const size_t n = std::min(se.x.size(), se.y.size());
      const size_t stride = std::max<size_t>(1, n / static_cast<size_t>(2 * pw));
      o << "<polyline fill=\"none\" stroke=\"" << colour << "\" stroke-width=\"1.5\""
        << (se.dashed ? " stroke-dasharray=\"6,4\"" : "") << " points=\"";
      for (size_t i = 0; i < n; i += stride) {
        if (!std::isfinite(se.x[i]) || !std::isfinite(se.y[i]) || (log_y && se.y[i] <= 0)) continue;
        char buf[48];
        std::snprintf(buf, sizeof buf, "%.1f,%.1f ", px(se.x[i]), py(se.y[i]));
        o << buf;
      }
      o << "\"/>\n";
      const int ly = y0 + top + 14 + static_cast<int>(s) * 18;
      o << "<line x1=\"" << left + pw + 12 << "\" y1=\"" << ly - 4 << "\" x2=\"" << left + pw + 36 << "\" y2=\"" << ly - 4
        << "\" stroke=\"" << colour << "\" stroke-width=\"2\"" << (se.dashed ? " stroke-dasharray=\"6,4\"" : "")
        << "/><text x=\"" << left + pw + 42 << "\" y=\"" << ly << "\">" << Esc(se.name) << "</text>\n";
    }
  }
  o << "</svg>\n";
  return o.str();
}

void WriteTextFile(const std::string& path, const std::string& text) {
  std::ofstream out(path);
  if (!out) throw std::invalid_argument("cannot write '" + path + "'");
  out << text;
}

}  // namespace report
