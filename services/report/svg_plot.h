// Line charts as self-contained SVG (convergence curves, trajectories): no plotting package is
// needed to look at a result, and any browser shows the file.
#pragma once

#include <string>
#include <vector>

namespace report {

struct Series {
  std::string name;
  std::vector<double> x, y;
  bool dashed = false;
};

struct Chart {
  std::string title, x_label, y_label;
  bool log_y = false;  // falls back to linear when a value is not positive
  std::vector<Series> series;
};

// Charts stacked vertically in one picture.
std::string RenderSvg(const std::vector<Chart>& charts, int width = 960, int chart_height = 250);
void WriteTextFile(const std::string& path, const std::string& text);

}  // namespace report
