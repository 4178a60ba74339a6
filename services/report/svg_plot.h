// Line charts as self-contained SVG (convergence curves, trajectories, engineering plots): no
// plotting package is needed to look at a result, and any browser shows the file.
#pragma once

#include <cmath>
#include <string>
#include <vector>

namespace report {

struct Series {
  std::string name;
  std::vector<double> x, y;
  bool dashed = false;
  int colour = -1;  // index into the palette; -1: by position in the chart
};

// A shaded area between lo and hi (an interquartile band, a tolerance band).
struct Band {
  std::string name;  // legend text; empty: no legend entry
  std::vector<double> x, lo, hi;
  int colour = -1;    // -1: grey
  double opacity = 0.2;
};

// A horizontal reference line (a limit, a hover value), drawn grey and dashed with its label.
struct HLine {
  std::string name;
  double y = 0;
};

struct Chart {
  std::string title, x_label, y_label;
  bool log_y = false;  // falls back to linear when a value is not positive
  std::vector<Series> series;
  std::vector<Band> bands;
  std::vector<HLine> hlines;
  bool equal_aspect = false;  // one metre is as long on both axes (projections of a path)
  std::vector<std::string> notes;  // extra legend lines (no marker)
  // A fixed y range (both finite), e.g. to zoom on a tolerance band; what lies outside is clipped.
  double y_min = NAN, y_max = NAN;
};

// Charts stacked vertically in one picture.
std::string RenderSvg(const std::vector<Chart>& charts, int width = 960, int chart_height = 250);
// Charts in a grid of `columns`, row by row, each cell chart_width x chart_height.
std::string RenderSvgGrid(const std::vector<Chart>& charts, int columns, int chart_width, int chart_height);
void WriteTextFile(const std::string& path, const std::string& text);
// `text` on stdout when `path` is empty; otherwise into that file, saying on stderr that `what` was
// written there.
void PrintOrWrite(const std::string& text, const std::string& path, const std::string& what);

// Text for SVG with the markup characters escaped.
std::string Esc(const std::string& s);

// Up to about n "nice" tick values covering [lo, hi] (steps of 1, 2 or 5 times a power of ten).
std::vector<double> NiceTicks(double lo, double hi, int n);

}  // namespace report
