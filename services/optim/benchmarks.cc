#include "optim/benchmarks.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <stdexcept>

namespace optim {
namespace {

constexpr double kPi = 3.14159265358979323846;

double U(double x, double a, double k, double m) {
  if (x > a) return k * std::pow(x - a, m);
  if (x < -a) return k * std::pow(-x - a, m);
  return 0.0;
}

// F7's noise term: a uniform [0, 1) drawn from a hash of the candidate, so that a candidate's
// value does not depend on when or where it is evaluated.
double HashUniform(const Vector& x) {
  std::uint64_t h = 0x9e3779b97f4a7c15ULL;
  for (double v : x) {
    std::uint64_t b;
    static_assert(sizeof b == sizeof v);
    __builtin_memcpy(&b, &v, sizeof b);
    h ^= b + 0x9e3779b97f4a7c15ULL + (h << 6) + (h >> 2);
    h ^= h >> 33;
    h *= 0xff51afd7ed558ccdULL;
    h ^= h >> 33;
  }
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

const double kFoxA[2][25] = {
    {-32, -16, 0, 16, 32, -32, -16, 0, 16, 32, -32, -16, 0, 16, 32, -32, -16, 0, 16, 32, -32, -16, 0, 16, 32},
    {-32, -32, -32, -32, -32, -16, -16, -16, -16, -16, 0, 0, 0, 0, 0, 16, 16, 16, 16, 16, 32, 32, 32, 32, 32}};
const double kKowA[11] = {0.1957, 0.1947, 0.1735, 0.1600, 0.0844, 0.0627, 0.0456, 0.0342, 0.0323, 0.0235, 0.0246};
const double kKowBInv[11] = {0.25, 0.5, 1, 2, 4, 6, 8, 10, 12, 14, 16};
const double kH3A[4][3] = {{3, 10, 30}, {0.1, 10, 35}, {3, 10, 30}, {0.1, 10, 35}};
const double kH3P[4][3] = {{0.3689, 0.1170, 0.2673}, {0.4699, 0.4387, 0.7470},
                           {0.1091, 0.8732, 0.5547}, {0.03815, 0.5743, 0.8828}};
const double kH6A[4][6] = {{10, 3, 17, 3.5, 1.7, 8}, {0.05, 10, 17, 0.1, 8, 14},
                           {3, 3.5, 1.7, 10, 17, 8}, {17, 8, 0.05, 10, 0.1, 14}};
const double kH6P[4][6] = {{0.1312, 0.1696, 0.5569, 0.0124, 0.8283, 0.5886},
                           {0.2329, 0.4135, 0.8307, 0.3736, 0.1004, 0.9991},
                           {0.2348, 0.1451, 0.3522, 0.2883, 0.3047, 0.6650},
                           {0.4047, 0.8828, 0.8732, 0.5743, 0.1091, 0.0381}};
const double kHC[4] = {1, 1.2, 3, 3.2};
const double kShA[10][4] = {{4, 4, 4, 4}, {1, 1, 1, 1}, {8, 8, 8, 8}, {6, 6, 6, 6}, {3, 7, 3, 7},
                            {2, 9, 2, 9}, {5, 5, 3, 3}, {8, 1, 8, 1}, {6, 2, 6, 2}, {7, 3.6, 7, 3.6}};
const double kShC[10] = {0.1, 0.2, 0.2, 0.4, 0.4, 0.6, 0.3, 0.7, 0.5, 0.5};

double Shekel(const Vector& x, int m) {
  double s = 0;
  for (int i = 0; i < m; ++i) {
    double d = 0;
    for (int j = 0; j < 4; ++j) d += (x[j] - kShA[i][j]) * (x[j] - kShA[i][j]);
    s -= 1.0 / (d + kShC[i]);
  }
  return s;
}

double Eval(int id, const Vector& x) {
  const int n = static_cast<int>(x.size());
  double s = 0;
  switch (id) {
    case 1:
      for (double v : x) s += v * v;
      return s;
    case 2: {
      double p = 1;
      for (double v : x) {
        s += std::abs(v);
        p *= std::abs(v);
      }
      return s + p;
    }
    case 3:
      for (int i = 0; i < n; ++i) {
        double inner = 0;
        for (int j = 0; j <= i; ++j) inner += x[j];
        s += inner * inner;
      }
      return s;
    case 4:
      for (double v : x) s = std::max(s, std::abs(v));
      return s;
    case 5:
      for (int i = 0; i + 1 < n; ++i) {
        s += 100 * (x[i + 1] - x[i] * x[i]) * (x[i + 1] - x[i] * x[i]) + (x[i] - 1) * (x[i] - 1);
      }
      return s;
    case 6:
      for (double v : x) s += std::floor(v + 0.5) * std::floor(v + 0.5);
      return s;
    case 7:
      for (int i = 0; i < n; ++i) s += (i + 1) * x[i] * x[i] * x[i] * x[i];
      return s + HashUniform(x);
    case 8:
      for (double v : x) s += -v * std::sin(std::sqrt(std::abs(v)));
      return s;
    case 9:
      for (double v : x) s += v * v - 10 * std::cos(2 * kPi * v) + 10;
      return s;
    case 10: {
      double s2 = 0;
      for (double v : x) {
        s += v * v;
        s2 += std::cos(2 * kPi * v);
      }
      return -20 * std::exp(-0.2 * std::sqrt(s / n)) - std::exp(s2 / n) + 20 + std::exp(1.0);
    }
    case 11: {
      double p = 1;
      for (int i = 0; i < n; ++i) {
        s += x[i] * x[i];
        p *= std::cos(x[i] / std::sqrt(i + 1.0));
      }
      return s / 4000 - p + 1;
    }
    case 12: {
      auto y = [&](int i) { return 1 + (x[i] + 1) / 4; };
      double t = 10 * std::pow(std::sin(kPi * y(0)), 2);
      for (int i = 0; i + 1 < n; ++i) {
        t += (y(i) - 1) * (y(i) - 1) * (1 + 10 * std::pow(std::sin(kPi * y(i + 1)), 2));
      }
      t += (y(n - 1) - 1) * (y(n - 1) - 1);
      for (double v : x) s += U(v, 10, 100, 4);
      return kPi / n * t + s;
    }
    case 13: {
      double t = std::pow(std::sin(3 * kPi * x[0]), 2);
      for (int i = 0; i < n; ++i) {
        t += (x[i] - 1) * (x[i] - 1) * (1 + std::pow(std::sin(3 * kPi * x[i] + 1), 2));
      }
      t += (x[n - 1] - 1) * (x[n - 1] - 1) * (1 + std::pow(std::sin(2 * kPi * x[n - 1]), 2));
      for (double v : x) s += U(v, 5, 100, 4);
      return 0.1 * t + s;
    }
    case 14: {
      double sum = 1.0 / 500;
      for (int j = 0; j < 25; ++j) {
        double inner = j + 1;
        for (int i = 0; i < 2; ++i) inner += std::pow(x[i] - kFoxA[i][j], 6);
        sum += 1.0 / inner;
      }
      return 1.0 / sum;
    }
    case 15:
      for (int i = 0; i < 11; ++i) {
        const double b = 1.0 / kKowBInv[i];
        const double r = kKowA[i] - x[0] * (b * b + b * x[1]) / (b * b + b * x[2] + x[3]);
        s += r * r;
      }
      return s;
    case 16:
      return 4 * x[0] * x[0] - 2.1 * std::pow(x[0], 4) + std::pow(x[0], 6) / 3 + x[0] * x[1] -
             4 * x[1] * x[1] + 4 * std::pow(x[1], 4);
    case 17: {
      const double t = x[1] - 5.1 / (4 * kPi * kPi) * x[0] * x[0] + 5 / kPi * x[0] - 6;
      return t * t + 10 * (1 - 1 / (8 * kPi)) * std::cos(x[0]) + 10;
    }
    case 18: {
      const double a = x[0] + x[1] + 1;
      const double b = 2 * x[0] - 3 * x[1];
      return (1 + a * a * (19 - 14 * x[0] + 3 * x[0] * x[0] - 14 * x[1] + 6 * x[0] * x[1] + 3 * x[1] * x[1])) *
             (30 + b * b * (18 - 32 * x[0] + 12 * x[0] * x[0] + 48 * x[1] - 36 * x[0] * x[1] + 27 * x[1] * x[1]));
    }
    case 19:
      for (int i = 0; i < 4; ++i) {
        double e = 0;
        for (int j = 0; j < 3; ++j) e += kH3A[i][j] * (x[j] - kH3P[i][j]) * (x[j] - kH3P[i][j]);
        s -= kHC[i] * std::exp(-e);
      }
      return s;
    case 20:
      for (int i = 0; i < 4; ++i) {
        double e = 0;
        for (int j = 0; j < 6; ++j) e += kH6A[i][j] * (x[j] - kH6P[i][j]) * (x[j] - kH6P[i][j]);
        s -= kHC[i] * std::exp(-e);
      }
      return s;
    case 21:
      return Shekel(x, 5);
    case 22:
      return Shekel(x, 7);
    case 23:
      return Shekel(x, 10);
  }
  return 0;
}

class Benchmark : public Problem {
 public:
  Benchmark(int id, BenchmarkInfo info, int dim) : id_(id), info_(std::move(info)), dim_(dim) {}
  std::string Name() const override { return info_.name; }
  int Dim() const override { return dim_; }
  Vector Lower() const override { return Vector(dim_, info_.lower); }
  Vector Upper() const override { return Vector(dim_, info_.upper); }
  Evaluation Evaluate(const Vector& x) const override { return Evaluation{Eval(id_, x), 0, EvalStatus::kOk}; }
  bool HasKnownMinimum() const override { return true; }
  double KnownMinimum() const override { return id_ == 8 ? -418.9828872724338 * dim_ : info_.f_min; }

 private:
  int id_;
  BenchmarkInfo info_;
  int dim_;
};

// A function moved off the origin and turned: F(x) = f(x* + R (x - o)), with f's minimiser x*, an
// orthonormal R and a shift o inside the middle 80 % of the box, so that F's minimum is f's, at o.
// On the origin-centred functions an algorithm that pulls its population towards the origin (GWO
// does: its leaders' moves are multiplicative about 0) looks better than it is; this shows it.
// R and o come from the function's number alone (seed 1000 + n), drawn from our own uniform and
// Box-Muller so they are the same bits with every standard library.
class ShiftedRotated : public Problem {
 public:
  ShiftedRotated(std::unique_ptr<Problem> base, std::string name, double minimiser, std::uint64_t seed)
      : base_(std::move(base)), name_(std::move(name)), minimiser_(minimiser) {
    const int n = base_->Dim();
    std::uint64_t state = seed * 0x9e3779b97f4a7c15ULL + 1;
    auto uniform = [&] {  // splitmix64
      std::uint64_t z = (state += 0x9e3779b97f4a7c15ULL);
      z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
      z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
      z ^= z >> 31;
      return (static_cast<double>(z >> 11) + 0.5) * (1.0 / 9007199254740992.0);
    };
    const Vector lo = base_->Lower(), hi = base_->Upper();
    shift_.resize(n);
    for (int d = 0; d < n; ++d) shift_[d] = lo[d] + (0.1 + 0.8 * uniform()) * (hi[d] - lo[d]);
    // Gaussian rows, then modified Gram-Schmidt: a uniformly random rotation (or reflection).
    rot_.assign(static_cast<size_t>(n) * n, 0.0);
    for (auto& v : rot_) v = std::sqrt(-2 * std::log(uniform())) * std::cos(2 * kPi * uniform());
    for (int i = 0; i < n; ++i) {
      double* ri = &rot_[static_cast<size_t>(i) * n];
      for (int j = 0; j < i; ++j) {
        const double* rj = &rot_[static_cast<size_t>(j) * n];
        double dot = 0;
        for (int k = 0; k < n; ++k) dot += ri[k] * rj[k];
        for (int k = 0; k < n; ++k) ri[k] -= dot * rj[k];
      }
      double norm = 0;
      for (int k = 0; k < n; ++k) norm += ri[k] * ri[k];
      norm = std::sqrt(norm);
      for (int k = 0; k < n; ++k) ri[k] /= norm;
    }
  }
  std::string Name() const override { return name_; }
  int Dim() const override { return base_->Dim(); }
  Vector Lower() const override { return base_->Lower(); }
  Vector Upper() const override { return base_->Upper(); }
  Evaluation Evaluate(const Vector& x) const override {
    const int n = Dim();
    Vector y(n, minimiser_);
    for (int i = 0; i < n; ++i) {
      const double* ri = &rot_[static_cast<size_t>(i) * n];
      for (int k = 0; k < n; ++k) y[i] += ri[k] * (x[k] - shift_[k]);
    }
    return base_->Evaluate(y);
  }
  bool HasKnownMinimum() const override { return true; }
  double KnownMinimum() const override { return base_->KnownMinimum(); }
  const Vector& shift() const { return shift_; }

 private:
  std::unique_ptr<Problem> base_;
  std::string name_;
  double minimiser_;
  Vector shift_;
  std::vector<double> rot_;  // row-major n x n
};

}  // namespace

std::vector<std::string> ShiftedRotatedNames() {
  return {"F1sr", "F2sr", "F3sr", "F4sr", "F5sr", "F6sr", "F7sr", "F9sr", "F10sr", "F11sr", "F12sr", "F13sr"};
}

std::vector<BenchmarkInfo> BenchmarkList() {
  return {
      {"F1", 30, false, -100, 100, 0},        {"F2", 30, false, -10, 10, 0},
      {"F3", 30, false, -100, 100, 0},        {"F4", 30, false, -100, 100, 0},
      {"F5", 30, false, -30, 30, 0},          {"F6", 30, false, -100, 100, 0},
      {"F7", 30, false, -1.28, 1.28, 0},      {"F8", 30, false, -500, 500, -12569.487},
      {"F9", 30, false, -5.12, 5.12, 0},      {"F10", 30, false, -32, 32, 0},
      {"F11", 30, false, -600, 600, 0},       {"F12", 30, false, -50, 50, 0},
      {"F13", 30, false, -50, 50, 0},         {"F14", 2, true, -65.536, 65.536, 0.998003838},
      {"F15", 4, true, -5, 5, 0.0003074861},  {"F16", 2, true, -5, 5, -1.0316284535},
      {"F17", 2, true, -5, 5, 0.397887358},   {"F18", 2, true, -2, 2, 3.0},
      {"F19", 3, true, 0, 1, -3.86278215},    {"F20", 6, true, 0, 1, -3.32236801},
      {"F21", 4, true, 0, 10, -10.1531997},   {"F22", 4, true, 0, 10, -10.4029406},
      {"F23", 4, true, 0, 10, -10.5364098},
  };
}

std::unique_ptr<Problem> MakeBenchmark(const std::string& name, int dim) {
  if (name.size() > 2 && name.compare(name.size() - 2, 2, "sr") == 0) {
    const std::string base = name.substr(0, name.size() - 2);
    const auto names = ShiftedRotatedNames();
    if (std::find(names.begin(), names.end(), name) == names.end()) {
      throw std::invalid_argument("benchmark function '" + name + "' has no shifted and rotated form; expected one of "
                                  "F1sr-F7sr, F9sr-F13sr");
    }
    const int n = std::stoi(base.substr(1));
    // f's minimiser on every axis: Rosenbrock's and F13's at 1, F12's at -1, the others' at 0.
    const double minimiser = n == 5 || n == 13 ? 1.0 : n == 12 ? -1.0 : 0.0;
    return std::make_unique<ShiftedRotated>(MakeBenchmark(base, dim), name, minimiser, 1000 + n);
  }
  const auto list = BenchmarkList();
  for (size_t i = 0; i < list.size(); ++i) {
    if (list[i].name != name) continue;
    if (dim == 0) dim = list[i].default_dim;
    if (list[i].fixed_dim && dim != list[i].default_dim) {
      throw std::invalid_argument(name + " is defined in " + std::to_string(list[i].default_dim) +
                                  " dimensions, got " + std::to_string(dim));
    }
    if (dim < 1) throw std::invalid_argument(name + " needs at least 1 dimension, got " + std::to_string(dim));
    return std::make_unique<Benchmark>(static_cast<int>(i) + 1, list[i], dim);
  }
  throw std::invalid_argument("benchmark function '" + name + "' is unknown; expected F1 ... F23");
}

}  // namespace optim
