#include "stability/margins.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <complex>
#include <functional>
#include <stdexcept>

#include "stability/closed_loop.h"
#include "stability/stability.h"

namespace stability {
namespace {

using Complex = std::complex<double>;

// x' = A x + B v, y = C x: the closed loop with one plant input broken, linearised at hover.
struct BrokenLoop {
  Eigen::MatrixXd a;
  Eigen::VectorXd b;
  Eigen::RowVectorXd c;
  // A = Q H Q^T with H upper Hessenberg, and Q^T B, C Q: a frequency response then costs O(n^2).
  Eigen::MatrixXd h;
  Eigen::VectorXd bq;
  Eigen::RowVectorXd cq;
};

BrokenLoop Linearise(const quadsim::Scenario& sc, const quadsim::Params& p, PlantInput input, double step) {
  const quadsim::ControlSetpoint sp{{0, 0, 0}, {0, 0, 0}, {0, 0, 0}, 0};
  std::array<double, 12> x0{};
  std::array<double, 6> integ0{};
  HoverTrim(sc, p, &x0, &integ0);
  // The plant, the acting integrators and the scenario's rotor and firmware dynamics
  // (closed_loop.h), broken where the command on `input` enters the rotors.
  const ClosedLoop loop(sc, p, sp);
  const int n = loop.size();
  const int broken = static_cast<int>(input);
  const Eigen::VectorXd z0 = loop.Equilibrium(x0, integ0);
  double v0 = 0;
  loop.Derivative(z0, broken, 0.0, &v0);  // closed at the trim: the plant receives what is commanded
  BrokenLoop out;
  out.a.resize(n, n);
  out.c.resize(n);
  for (int i = 0; i < n; ++i) {
    const double h = step * std::max(1.0, std::abs(z0[i]));
    Eigen::VectorXd zp = z0, zm = z0;
    zp[i] += h;
    zm[i] -= h;
    double yp = 0, ym = 0;
    const Eigen::VectorXd dp = loop.Derivative(zp, broken, v0, &yp), dm = loop.Derivative(zm, broken, v0, &ym);
    out.a.col(i) = (dp - dm) / (2 * h);
    out.c[i] = (yp - ym) / (2 * h);
  }
  const double hv = step * std::max(1.0, std::abs(v0));
  out.b = (loop.Derivative(z0, broken, v0 + hv, nullptr) - loop.Derivative(z0, broken, v0 - hv, nullptr)) / (2 * hv);
  const Eigen::HessenbergDecomposition<Eigen::MatrixXd> hd(out.a);
  out.h = hd.matrixH();
  const Eigen::MatrixXd q = hd.matrixQ();
  out.bq = q.transpose() * out.b;
  out.cq = out.c * q;
  return out;
}

double Abscissa(const Eigen::MatrixXd& m) {
  Eigen::EigenSolver<Eigen::MatrixXd> es(m, false);
  if (es.info() != Eigen::Success) throw std::runtime_error("eigenvalue computation did not converge");
  double out = -INFINITY;
  for (int i = 0; i < es.eigenvalues().size(); ++i) out = std::max(out, es.eigenvalues()[i].real());
  return out;
}

// The loop closed with gain k (v = k y) is stable: every eigenvalue of A + k B C in the open left
// half-plane (a tolerance for the zero eigenvalues of a loop opened at k -> 0).
bool StableAt(const BrokenLoop& l, double k) { return Abscissa(l.a + k * l.b * l.c) < -1e-9; }

// L(jw) = -C (jw I - A)^-1 B = -C Q (jw I - H)^-1 Q^T B: Gaussian elimination on the Hessenberg
// matrix, pivoting between the two rows that hold each column's only entries below the diagonal.
Complex ReturnRatio(const BrokenLoop& l, double w) {
  const int n = static_cast<int>(l.h.rows());
  Eigen::MatrixXcd m = -l.h.cast<Complex>();
  m.diagonal().array() += Complex(0, w);
  Eigen::VectorXcd y = l.bq.cast<Complex>();
  for (int k = 0; k + 1 < n; ++k) {
    if (std::abs(m(k + 1, k)) > std::abs(m(k, k))) {
      m.row(k).segment(k, n - k).swap(m.row(k + 1).segment(k, n - k));
      std::swap(y[k], y[k + 1]);
    }
    if (m(k + 1, k) == Complex(0, 0)) continue;
    const Complex f = m(k + 1, k) / m(k, k);
    m.row(k + 1).segment(k, n - k) -= f * m.row(k).segment(k, n - k);
    y[k + 1] -= f * y[k];
  }
  for (int k = n - 1; k >= 0; --k) {
    Complex acc = y[k];
    for (int j = k + 1; j < n; ++j) acc -= m(k, j) * y[j];
    y[k] = acc / m(k, k);
  }
  Complex out(0, 0);
  for (int i = 0; i < n; ++i) out += l.cq[i] * y[i];
  return -out;
}

// The gains k at which the loop closed with gain k may change stability: an eigenvalue of
// A + k B C crosses the imaginary axis at s = j w only where 1 + k L(j w) = 0, that is where L(j w)
// is real and negative (k = -1 / L), found on the grid where Im L changes sign and refined by
// bisection; and at w = 0 when L(0) is finite, real and negative.
std::vector<double> CrossingGains(const BrokenLoop& l, const MarginOptions& opt, double w_max) {
  std::vector<double> ks;
  const Complex l0 = ReturnRatio(l, 0.0);
  if (std::isfinite(l0.real()) && l0.real() < 0) ks.push_back(-1.0 / l0.real());
  const double lw0 = std::log(opt.w_min_rad_s), lw1 = std::log(w_max);
  double prev_lw = lw0, prev_im = ReturnRatio(l, opt.w_min_rad_s).imag();
  for (int i = 1; i < opt.grid_points; ++i) {
    const double lw = lw0 + (lw1 - lw0) * i / (opt.grid_points - 1);
    const double im = ReturnRatio(l, std::exp(lw)).imag();
    if ((im < 0) != (prev_im < 0)) {
      double a = prev_lw, b = lw, ga = prev_im;
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (a + b);
        const double gm = ReturnRatio(l, std::exp(mid)).imag();
        if ((gm < 0) == (ga < 0)) {
          a = mid;
          ga = gm;
        } else {
          b = mid;
        }
      }
      const Complex lc = ReturnRatio(l, std::exp(0.5 * (a + b)));
      if (lc.real() < 0 && std::isfinite(lc.real())) ks.push_back(-1.0 / lc.real());
    }
    prev_lw = lw;
    prev_im = im;
  }
  std::sort(ks.begin(), ks.end());
  return ks;
}

// Refines a root of g between log-frequencies a and b (g(a) and g(b) of opposite signs).
double Bisect(const std::function<double(double)>& g, double a, double b) {
  double ga = g(std::exp(a));
  for (int it = 0; it < 60; ++it) {
    const double m = 0.5 * (a + b);
    const double gm = g(std::exp(m));
    if ((gm < 0) == (ga < 0)) {
      a = m;
      ga = gm;
    } else {
      b = m;
    }
  }
  return std::exp(0.5 * (a + b));
}

// The first factor, going from 1 by `ratio` per step up to 1e6 (or down to 1e-6), at which the loop
// is unstable, refined by bisection in log k; +infinity when there is none. 240 eigenvalue
// problems a direction: the fallback of FirstUnstable below.
double ScanFirstUnstable(const BrokenLoop& l, double ratio) {
  double good = 1;
  for (int i = 1; i <= 120; ++i) {  // 1 dB steps over six decades
    const double k = std::pow(ratio, i);
    if (StableAt(l, k)) {
      good = k;
      continue;
    }
    double lo = std::log(good), hi = std::log(k);
    for (int it = 0; it < 60; ++it) {
      const double mid = 0.5 * (lo + hi);
      (StableAt(l, std::exp(mid)) ? lo : hi) = mid;
    }
    return std::exp(0.5 * (lo + hi));
  }
  return INFINITY;
}

// The first factor above 1 (up) or below 1 (down), within 1e6, past which the loop closed with it
// is unstable. Stability can change only at the crossing gains, so it is constant between two of
// them: each interval is checked at its geometric midpoint on the eigenvalues of A + k B C, and the
// first unstable one ends the margin. The checks also catch a crossing the grid missed (an
// interval found unstable before its candidate, or no candidate but an unstable loop at 1e6): then
// the exhaustive scan decides.
double FirstUnstable(const BrokenLoop& l, const std::vector<double>& ks, bool up) {
  std::vector<double> beyond;
  for (double k : ks) {
    if (up ? (k > 1 && k < 1e6) : (k < 1 && k > 1e-6)) beyond.push_back(k);
  }
  if (!up) std::reverse(beyond.begin(), beyond.end());
  const double end = up ? 1e6 : 1e-6;
  const double scan_ratio = std::pow(10.0, up ? 0.05 : -0.05);
  double prev = 1;
  for (size_t i = 0; i < beyond.size(); ++i) {
    if (!StableAt(l, std::sqrt(prev * beyond[i]))) return ScanFirstUnstable(l, scan_ratio);
    const double next = i + 1 < beyond.size() ? beyond[i + 1] : end;
    if (!StableAt(l, std::sqrt(beyond[i] * next))) return beyond[i];
    prev = beyond[i];
  }
  if (!StableAt(l, std::sqrt(prev * end))) return ScanFirstUnstable(l, scan_ratio);
  return INFINITY;
}

}  // namespace

const char* PlantInputName(PlantInput u) {
  switch (u) {
    case PlantInput::kThrust:
      return "thrust";
    case PlantInput::kTorqueX:
      return "roll torque";
    case PlantInput::kTorqueY:
      return "pitch torque";
    case PlantInput::kTorqueZ:
      return "yaw torque";
  }
  return "?";
}

double LoopMargins::gain_margin_up_db() const { return 20 * std::log10(gain_margin_up); }
double LoopMargins::gain_margin_down_db() const { return 20 * std::log10(gain_margin_down); }

std::array<LoopMargins, kNumPlantInputs> PlantInputMargins(const quadsim::Scenario& sc, const quadsim::Params& p,
                                                          const MarginOptions& opt) {
  if (!(opt.w_min_rad_s > 0) || !(opt.w_max_rad_s > opt.w_min_rad_s) || opt.grid_points < 10) {
    throw std::invalid_argument("PlantInputMargins: the frequency grid needs 0 < w_min < w_max and >= 10 points");
  }
  std::array<LoopMargins, kNumPlantInputs> out;
  for (int u = 0; u < kNumPlantInputs; ++u) {
    LoopMargins& m = out[u];
    m.input = static_cast<PlantInput>(u);
    const BrokenLoop l = Linearise(sc, p, m.input, opt.jacobian_step);
    m.closed_loop_stable = StableAt(l, 1.0);
    if (m.closed_loop_stable) {
      // Phase crossings of fast modes (a short delay, a high filter corner) may lie beyond the
      // grid's end: it reaches ten times the largest eigenvalue of A as well.
      Eigen::EigenSolver<Eigen::MatrixXd> es(l.a, false);
      double radius = 0;
      if (es.info() == Eigen::Success) {
        for (int i = 0; i < es.eigenvalues().size(); ++i) radius = std::max(radius, std::abs(es.eigenvalues()[i]));
      }
      const std::vector<double> ks = CrossingGains(l, opt, std::max(opt.w_max_rad_s, 10 * radius));
      m.gain_margin_up = FirstUnstable(l, ks, true);
      const double down = FirstUnstable(l, ks, false);
      m.gain_margin_down = std::isinf(down) ? INFINITY : 1.0 / down;
    } else {
      m.gain_margin_up = m.gain_margin_down = 0;
    }
    // The frequency response on the grid: crossovers, the sensitivity peak and the disk margin.
    const double lw0 = std::log(opt.w_min_rad_s), lw1 = std::log(opt.w_max_rad_s);
    double prev_lw = lw0, prev_mag = std::abs(ReturnRatio(l, opt.w_min_rad_s));
    double worst_disk = 0;
    m.sensitivity_peak = 0;
    for (int i = 0; i < opt.grid_points; ++i) {
      const double lw = lw0 + (lw1 - lw0) * i / (opt.grid_points - 1);
      const double w = std::exp(lw);
      const Complex lj = ReturnRatio(l, w);
      const Complex s = 1.0 / (1.0 + lj);
      if (std::abs(s) > m.sensitivity_peak) {
        m.sensitivity_peak = std::abs(s);
        m.sensitivity_peak_rad_s = w;
      }
      worst_disk = std::max(worst_disk, std::abs(s - 0.5));
      const double mag = std::abs(lj);
      if (i > 0 && (mag - 1) * (prev_mag - 1) <= 0 && mag != prev_mag) {
        const double wc = Bisect([&](double f) { return std::abs(ReturnRatio(l, f)) - 1; }, prev_lw, lw);
        const double pm = 180.0 - std::abs(std::arg(ReturnRatio(l, wc))) * 180.0 / M_PI;
        if (pm < m.phase_margin_deg) {
          m.phase_margin_deg = pm;
          m.crossover_rad_s = wc;
        }
        // A delay tau lags L by w tau: the loop reaches -1 once the lag turns L onto the negative
        // real axis, clockwise from where it is (more than the phase margin when arg L > 0).
        const double lag = std::fmod(std::arg(ReturnRatio(l, wc)) + 3 * M_PI, 2 * M_PI);
        m.delay_margin_s = std::min(m.delay_margin_s, lag / wc);
      }
      prev_lw = lw;
      prev_mag = mag;
    }
    m.disk_margin = worst_disk > 0 ? 1.0 / worst_disk : INFINITY;
    const double a = m.disk_margin;
    m.disk_gain_low = a >= 2 ? 0.0 : (2 - a) / (2 + a);
    m.disk_gain_high = a >= 2 ? INFINITY : (2 + a) / (2 - a);
    m.disk_phase_deg = 2 * std::atan(a / 2) * 180.0 / M_PI;
  }
  return out;
}

}  // namespace stability
