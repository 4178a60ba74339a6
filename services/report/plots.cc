#include "report/plots.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <stdexcept>

namespace report {
namespace {

// Numbers in labels and legends: four significant digits.
std::string Num4g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.4g", v);
  return buf;
}

constexpr double kRadToDeg = 57.29577951308232;
const char* kAxis[3] = {"x", "y", "z"};


Chart Projection(const std::vector<quadsim::TraceRow>& trace, int a, int b, const std::string& title) {
  Series ref{"reference", {}, {}, true, 0}, pos{"flown", {}, {}, false, 1};
  for (const auto& r : trace) {
    ref.x.push_back(r.ref[a]);
    ref.y.push_back(r.ref[b]);
    pos.x.push_back(r.state[a]);
    pos.y.push_back(r.state[b]);
  }
  Chart c;
  c.title = title;
  c.x_label = std::string(kAxis[a]) + " [m]";
  c.y_label = std::string(kAxis[b]) + " [m]";
  c.equal_aspect = true;
  c.series = {ref, pos};
  return c;
}

// An isometric view of the path inside its bounding box, drawn into `o` at (x0, y0).
void Draw3d(std::ostringstream& o, const std::vector<quadsim::TraceRow>& trace, const std::string& title, int x0,
            int y0, int width, int height) {
  double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
  for (const auto& r : trace) {
    for (int a = 0; a < 3; ++a) {
      for (double v : {r.ref[a], r.state[a]}) {
        if (!std::isfinite(v)) continue;
        lo[a] = std::min(lo[a], v);
        hi[a] = std::max(hi[a], v);
      }
    }
  }
  for (int a = 0; a < 3; ++a) {
    if (!std::isfinite(lo[a])) lo[a] = hi[a] = 0;
    if (hi[a] - lo[a] < 0.1) {
      const double m = 0.5 * (lo[a] + hi[a]);
      lo[a] = m - 0.05;
      hi[a] = m + 0.05;
    }
  }
  // Equal scale on the three axes, so that a circle looks like one; a path much longer along one
  // axis than another (a helix along x) gets a unit cube instead, and says so.
  const double span = std::max({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  const double least = std::min({hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]});
  const bool equal = span <= 4 * least;
  double scale[3];
  for (int a = 0; a < 3; ++a) scale[a] = equal ? span : hi[a] - lo[a];
  const double az = 0.7853981633974483, el = 0.5235987755982988;  // 45 deg azimuth, 30 deg elevation
  auto proj = [&](double x, double y, double z, double* u, double* v) {
    const double xs = (x - lo[0]) / scale[0], ys = (y - lo[1]) / scale[1], zs = (z - lo[2]) / scale[2];
    *u = xs * std::cos(az) - ys * std::sin(az);
    *v = -(xs * std::sin(az) + ys * std::cos(az)) * std::sin(el) - zs * std::cos(el);
  };
  double umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
  for (int i = 0; i < 8; ++i) {
    double u, v;
    proj(i & 1 ? hi[0] : lo[0], i & 2 ? hi[1] : lo[1], i & 4 ? hi[2] : lo[2], &u, &v);
    umin = std::min(umin, u);
    umax = std::max(umax, u);
    vmin = std::min(vmin, v);
    vmax = std::max(vmax, v);
  }
  const int margin = 60, top = 34, legend_w = 120;
  const double s = std::min((width - 2 * margin - legend_w) / (umax - umin), (height - top - margin) / (vmax - vmin));
  const double ox = x0 + margin - umin * s, oy = y0 + top + 10 - vmin * s;
  auto P = [&](double x, double y, double z) {
    double u, v;
    proj(x, y, z, &u, &v);
    return std::pair<double, double>{ox + u * s, oy + v * s};
  };
  auto line = [&](std::pair<double, double> a, std::pair<double, double> b, const char* style) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "<line x1=\"%.1f\" y1=\"%.1f\" x2=\"%.1f\" y2=\"%.1f\" %s/>\n", a.first, a.second,
                  b.first, b.second, style);
    o << buf;
  };
  auto text = [&](std::pair<double, double> p, double dx, double dy, const std::string& t, const char* anchor) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "<text x=\"%.1f\" y=\"%.1f\" text-anchor=\"%s\">", p.first + dx, p.second + dy,
                  anchor);
    o << buf << Esc(t) << "</text>\n";
  };
  o << "<text x=\"" << x0 + margin << "\" y=\"" << y0 + 18 << "\" font-size=\"14\" font-weight=\"bold\">"
    << Esc(title) << "</text>\n";
  if (!equal) {
    o << "<text x=\"" << x0 + margin << "\" y=\"" << y0 + height - 8 << "\" fill=\"#444\">axes not to scale</text>\n";
  }
  // The floor (z = lo) with a grid, and the three back walls' edges.
  const char* grid = "stroke=\"#e4e4e4\"";
  for (double t : NiceTicks(lo[0], hi[0], 5)) line(P(t, lo[1], lo[2]), P(t, hi[1], lo[2]), grid);
  for (double t : NiceTicks(lo[1], hi[1], 5)) line(P(lo[0], t, lo[2]), P(hi[0], t, lo[2]), grid);
  for (double t : NiceTicks(lo[2], hi[2], 5)) {
    line(P(lo[0], hi[1], t), P(hi[0], hi[1], t), grid);
    line(P(hi[0], lo[1], t), P(hi[0], hi[1], t), grid);
  }
  const char* edge = "stroke=\"#444\"";
  line(P(lo[0], lo[1], lo[2]), P(hi[0], lo[1], lo[2]), edge);
  line(P(lo[0], lo[1], lo[2]), P(lo[0], hi[1], lo[2]), edge);
  line(P(hi[0], lo[1], lo[2]), P(hi[0], hi[1], lo[2]), edge);
  line(P(lo[0], hi[1], lo[2]), P(hi[0], hi[1], lo[2]), edge);
  line(P(hi[0], hi[1], lo[2]), P(hi[0], hi[1], hi[2]), edge);
  line(P(lo[0], hi[1], lo[2]), P(lo[0], hi[1], hi[2]), edge);
  line(P(hi[0], lo[1], lo[2]), P(hi[0], lo[1], hi[2]), edge);
  // Ticks and labels on the front edges: x along y = lo, y along x = lo... the visible ones.
  for (double t : NiceTicks(lo[0], hi[0], 5)) {
    line(P(t, lo[1], lo[2]), P(t, lo[1] - 0.03 * scale[1], lo[2]), edge);
    text(P(t, lo[1], lo[2]), 0, 16, Num4g(t), "middle");
  }
  for (double t : NiceTicks(lo[1], hi[1], 5)) {
    line(P(lo[0], t, lo[2]), P(lo[0] - 0.03 * scale[0], t, lo[2]), edge);
    text(P(lo[0], t, lo[2]), -4, 16, Num4g(t), "end");
  }
  for (double t : NiceTicks(lo[2], hi[2], 5)) {
    line(P(hi[0], lo[1], t), P(hi[0] + 0.02 * scale[0], lo[1] - 0.02 * scale[1], t), edge);
    text(P(hi[0], lo[1], t), 10, 4, Num4g(t), "start");
  }
  text(P(0.5 * (lo[0] + hi[0]), lo[1], lo[2]), 30, 36, "x [m]", "middle");
  text(P(lo[0], 0.5 * (lo[1] + hi[1]), lo[2]), -30, 36, "y [m]", "middle");
  text(P(hi[0], lo[1], 0.5 * (lo[2] + hi[2])), 48, 0, "z [m]", "start");
  // Reference dashed, flown path solid; a thinned polyline of about 1500 points.
  const size_t stride = std::max<size_t>(1, trace.size() / 1500);
  for (int which = 0; which < 2; ++which) {
    o << "<polyline fill=\"none\" stroke=\"" << (which == 0 ? "#1f77b4" : "#d62728") << "\" stroke-width=\"1.5\""
      << (which == 0 ? " stroke-dasharray=\"6,4\"" : "") << " points=\"";
    for (size_t i = 0; i < trace.size(); i += stride) {
      const double* p = which == 0 ? trace[i].ref : trace[i].state;
      if (!std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2])) continue;
      auto q = P(p[0], p[1], p[2]);
      char buf[48];
      std::snprintf(buf, sizeof buf, "%.1f,%.1f ", q.first, q.second);
      o << buf;
    }
    o << "\"/>\n";
  }
  if (!trace.empty()) {
    auto st = P(trace.front().state[0], trace.front().state[1], trace.front().state[2]);
    o << "<circle cx=\"" << st.first << "\" cy=\"" << st.second << "\" r=\"4\" fill=\"#2ca02c\"/>\n";
  }
  const int lx = x0 + width - legend_w - 10, ly = y0 + top + 20;
  o << "<line x1=\"" << lx << "\" y1=\"" << ly - 4 << "\" x2=\"" << lx + 24 << "\" y2=\"" << ly - 4
    << "\" stroke=\"#1f77b4\" stroke-width=\"2\" stroke-dasharray=\"6,4\"/><text x=\"" << lx + 30 << "\" y=\"" << ly
    << "\">reference</text>\n";
  o << "<line x1=\"" << lx << "\" y1=\"" << ly + 13 << "\" x2=\"" << lx + 24 << "\" y2=\"" << ly + 13
    << "\" stroke=\"#d62728\" stroke-width=\"2\"/><text x=\"" << lx + 30 << "\" y=\"" << ly + 17 << "\">flown</text>\n";
  o << "<circle cx=\"" << lx + 12 << "\" cy=\"" << ly + 30 << "\" r=\"4\" fill=\"#2ca02c\"/><text x=\"" << lx + 30
    << "\" y=\"" << ly + 34 << "\">start</text>\n";
}

std::string SvgOpen(int width, int height) {
  std::ostringstream o;
  o << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width << "\" height=\"" << height
    << "\" font-family=\"DejaVu Sans, Arial, sans-serif\" font-size=\"12\">\n<rect width=\"100%\" height=\"100%\" "
       "fill=\"white\"/>\n";
  return o.str();
}

// Drops the outer <svg ...> and </svg> of a rendered picture so that it can be nested.
std::string Nested(const std::string& svg, int x, int y) {
  const size_t open_end = svg.find('>');
  const size_t close = svg.rfind("</svg>");
  std::string head = svg.substr(0, open_end);
  head.replace(0, 4, "<svg x=\"" + std::to_string(x) + "\" y=\"" + std::to_string(y) + "\"");
  return head + ">" + svg.substr(open_end + 1, close - open_end - 1) + "</svg>\n";
}

}  // namespace

std::string PathSvg(const std::vector<quadsim::TraceRow>& trace, const std::string& title) {
  const int w = 560, h = 440;
  std::ostringstream o;
  o << SvgOpen(2 * w, 2 * h);
  // The grid's first cell stays empty (a chart without data draws nothing): the 3-D view goes there.
  o << Nested(RenderSvgGrid({Chart{}, Projection(trace, 0, 1, "x-y projection (top view)"),
                             Projection(trace, 1, 2, "y-z projection (side view)"),
                             Projection(trace, 0, 2, "x-z projection (front view)")},
                            2, w, h),
              0, 0);
  Draw3d(o, trace, title + ": path", 0, 0, w, h);
  o << "</svg>\n";
  return o.str();
}

std::array<double, 3> SettlingBands(const std::vector<quadsim::TraceRow>& trace,
                                    const std::vector<quadsim::StepSegmentMetrics>& steps) {
  std::array<double, 3> band{};
  std::array<double, 3> largest_step{};
  for (const auto& s : steps) {
    if (s.axis >= 0 && s.axis < 3) largest_step[s.axis] = std::max(largest_step[s.axis], std::abs(s.to - s.from));
  }
  for (int a = 0; a < 3; ++a) {
    if (largest_step[a] > 0) {
      band[a] = 0.02 * largest_step[a];
      continue;
    }
    double lo = INFINITY, hi = -INFINITY;
    for (const auto& r : trace) {
      lo = std::min(lo, r.ref[a]);
      hi = std::max(hi, r.ref[a]);
    }
    band[a] = std::isfinite(hi - lo) ? 0.02 * (hi - lo) : 0;
  }
  return band;
}

std::string TrackingErrorSvg(const std::vector<quadsim::TraceRow>& trace,
                             const std::vector<quadsim::StepSegmentMetrics>& steps, const std::string& title) {
  const auto band = SettlingBands(trace, steps);
  // Left: the whole error; right: zoomed on the settling band, where settling is judged.
  std::vector<Chart> charts;
  for (int a = 0; a < 3; ++a) {
    Series e{"e" + std::string(kAxis[a]), {}, {}, false, a};
    for (const auto& r : trace) {
      e.x.push_back(r.t);
      e.y.push_back(r.ref[a] - r.state[a]);
    }
    Chart c;
    c.title = title + ": e" + kAxis[a] + " = " + kAxis[a] + "_ref - " + kAxis[a];
    c.x_label = "t [s]";
    c.y_label = "e" + std::string(kAxis[a]) + " [m]";
    c.series = {e};
    if (band[a] > 0 && !trace.empty()) {
      Band b;
      b.name = "±" + Num4g(band[a]) + " m band";
      b.x = {trace.front().t, trace.back().t};
      b.lo = {-band[a], -band[a]};
      b.hi = {band[a], band[a]};
      b.colour = 2;
      b.opacity = 0.25;
      c.bands = {b};
    }
    Chart zoom = c;
    zoom.title = "zoom on the settling band";
    if (band[a] > 0) {
      zoom.y_min = -5 * band[a];
      zoom.y_max = 5 * band[a];
    }
    charts.push_back(c);
    charts.push_back(zoom);
  }
  return RenderSvgGrid(charts, 2, 640, 230);
}

std::string ControlInputsSvg(const std::vector<quadsim::TraceRow>& trace, const quadsim::PlantParams& plant,
                             const std::string& title) {
  const double w2 = plant.rotor_speed_max * plant.rotor_speed_max;
  const bool spec = plant.SpecMixer();
  double ft_max = 4 * plant.thrust_coeff * w2;
  double tau_xy_max = plant.arm_m * plant.thrust_coeff * w2;
  double tau_z_max = 2 * plant.drag_coeff * w2;
  double hover = plant.HoverRotorSpeed();
  quadsim::Rotor layout[quadsim::kMaxRotors];
  const int n = plant.Layout(layout);
  if (!spec) {
    // Another layout: each limit is what its rotors on one side at full speed give.
    ft_max = plant.MaxThrust();
    double roll = 0, yaw = 0;
    for (int i = 0; i < n; ++i) {
      roll += layout[i].y_m > 0 ? layout[i].y_m * layout[i].thrust_coeff * w2 : 0.0;
      yaw += layout[i].sign > 0 ? layout[i].torque_coeff * w2 : 0.0;
    }
    tau_xy_max = roll;
    tau_z_max = yaw;
    hover = plant.HoverRotorSpeeds()[0];
  }
  std::vector<double> t;
  Series ft{"f_t", {}, {}, false, 0};
  Series tau[3] = {{"τx", {}, {}, false, 0}, {"τy", {}, {}, false, 1}, {"τz", {}, {}, false, 2}};
  std::vector<Series> rotor;
  for (int i = 0; i < n; ++i) rotor.push_back({"Ω" + std::to_string(i + 1), {}, {}, false, i});
  for (const auto& r : trace) {
    ft.x.push_back(r.t);
    ft.y.push_back(r.cmd[0]);
    for (int i = 0; i < 3; ++i) {
      tau[i].x.push_back(r.t);
      tau[i].y.push_back(r.cmd[1 + i]);
    }
    for (int i = 0; i < n; ++i) {
      rotor[static_cast<size_t>(i)].x.push_back(r.t);
      rotor[static_cast<size_t>(i)].y.push_back(r.rotor[i]);
    }
  }
  Chart c_ft;
  c_ft.title = title + ": thrust";
  c_ft.x_label = "t [s]";
  c_ft.y_label = "f_t [N]";
  c_ft.series = {ft};
  c_ft.hlines = {{(spec ? "max 4bΩmax² " : "max Σb_iΩmax² ") + Num4g(ft_max) + " N", ft_max},
                 {"weight mg " + Num4g(plant.mass_kg * plant.gravity) + " N", plant.mass_kg * plant.gravity}};
  Chart c_xy;
  c_xy.title = title + ": roll and pitch torques";
  c_xy.x_label = "t [s]";
  c_xy.y_label = "τ [N m]";
  c_xy.series = {tau[0], tau[1]};
  c_xy.hlines = {{(spec ? "±lbΩmax² " : "±max ") + Num4g(tau_xy_max) + " N m", tau_xy_max}, {"", -tau_xy_max}};
  Chart c_z;
  c_z.title = title + ": yaw torque";
  c_z.x_label = "t [s]";
  c_z.y_label = "τz [N m]";
  c_z.series = {tau[2]};
  c_z.hlines = {{(spec ? "±2dΩmax² " : "±max ") + Num4g(tau_z_max) + " N m", tau_z_max}, {"", -tau_z_max}};
  c_z.series[0].colour = 2;
  Chart c_r;
  c_r.title = title + ": rotor speeds";
  c_r.x_label = "t [s]";
  c_r.y_label = "Ω [rad/s]";
  c_r.series = rotor;
  c_r.hlines = {{"Ωmax " + Num4g(plant.rotor_speed_max) + " rad/s", plant.rotor_speed_max},
                {"hover " + Num4g(hover) + " rad/s", hover},
                {"", 0.0}};
  // The torque limits dwarf the torques of a calm flight; say so instead of hiding the signal.
  for (Chart* c : {&c_xy, &c_z}) {
    double peak = 0;
    for (const auto& s : c->series) {
      for (double v : s.y) peak = std::max(peak, std::abs(v));
    }
    const double limit = c->hlines.front().y;
    if (peak < 0.05 * limit) {
      c->notes.push_back("limit ±" + Num4g(limit) + " N m");
      c->notes.push_back("is off this scale");
      c->notes.push_back("(peak " + Num4g(peak) + " N m)");
      c->hlines.clear();
    }
  }
  return RenderSvg({c_ft, c_xy, c_z, c_r}, 960, 230);
}

}  // namespace report
