#include "stats/stats.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <stdexcept>
#include <string>

namespace stats {
namespace {

void RequireFinite(const std::vector<double>& v, const char* what) {
  for (size_t i = 0; i < v.size(); ++i) {
    if (!std::isfinite(v[i])) {
      throw std::invalid_argument(std::string(what) + "[" + std::to_string(i) + "] is not finite (" +
                                  std::to_string(v[i]) + ")");
    }
  }
}

void RequireNonEmpty(const std::vector<double>& v, const char* what) {
  if (v.empty()) throw std::invalid_argument(std::string(what) + " is empty");
}

// Sum over groups of tied values of t^3 - t.
double TieTerm(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  double sum = 0;
  for (size_t i = 0; i < v.size();) {
    size_t j = i;
    while (j < v.size() && v[j] == v[i]) ++j;
    const double t = static_cast<double>(j - i);
    sum += t * t * t - t;
    i = j;
  }
  return sum;
}

}  // namespace

double NormalSf(double z) { return 0.5 * std::erfc(z / std::sqrt(2.0)); }

std::vector<double> Ranks(const std::vector<double>& v) {
  RequireFinite(v, "sample");
  std::vector<size_t> order(v.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return v[a] < v[b]; });
  std::vector<double> ranks(v.size());
  for (size_t i = 0; i < order.size();) {
    size_t j = i;
    while (j < order.size() && v[order[j]] == v[order[i]]) ++j;
    const double mid = 0.5 * static_cast<double>(i + 1 + j);  // mean of ranks i+1 .. j
    for (size_t k = i; k < j; ++k) ranks[order[k]] = mid;
    i = j;
  }
  return ranks;
}

double Quantile(std::vector<double> v, double q) {
  RequireNonEmpty(v, "sample");
  RequireFinite(v, "sample");
  if (!(q >= 0 && q <= 1)) throw std::invalid_argument("quantile " + std::to_string(q) + " is not in [0, 1]");
  std::sort(v.begin(), v.end());
  const double h = (static_cast<double>(v.size()) - 1) * q;
  const size_t lo = static_cast<size_t>(std::floor(h));
  if (lo + 1 >= v.size()) return v.back();
  return v[lo] + (h - static_cast<double>(lo)) * (v[lo + 1] - v[lo]);
}

double Median(const std::vector<double>& v) { return Quantile(v, 0.5); }

Quartiles QuartilesOf(const std::vector<double>& v) {
  return Quartiles{Quantile(v, 0.25), Quantile(v, 0.5), Quantile(v, 0.75)};
}

TestResult MannWhitneyU(const std::vector<double>& x, const std::vector<double>& y) {
  RequireNonEmpty(x, "first sample");
  RequireNonEmpty(y, "second sample");
  RequireFinite(x, "first sample");
  RequireFinite(y, "second sample");
  std::vector<double> all = x;
  all.insert(all.end(), y.begin(), y.end());
  const std::vector<double> r = Ranks(all);
  const double n1 = static_cast<double>(x.size()), n2 = static_cast<double>(y.size()), n = n1 + n2;
  double r1 = 0;
  for (size_t i = 0; i < x.size(); ++i) r1 += r[i];
  TestResult t;
  t.statistic = r1 - n1 * (n1 + 1) / 2;  // U of x
  const double mean = n1 * n2 / 2;
  const double var = n1 * n2 / 12 * ((n + 1) - TieTerm(all) / (n * (n - 1)));
  if (!(var > 0)) return t;  // every value tied: no evidence either way
  const double u = std::max(t.statistic, n1 * n2 - t.statistic);
  t.z = (u - mean - 0.5) / std::sqrt(var);
  t.p = std::min(1.0, 2 * NormalSf(t.z));
  return t;
}

TestResult WilcoxonSignedRank(const std::vector<double>& x, const std::vector<double>& y) {
  if (x.size() != y.size()) {
    throw std::invalid_argument("paired samples differ in size: " + std::to_string(x.size()) + " and " +
                                std::to_string(y.size()));
  }
  RequireFinite(x, "first sample");
  RequireFinite(y, "second sample");
  std::vector<double> d;
  for (size_t i = 0; i < x.size(); ++i) {
    if (x[i] != y[i]) d.push_back(x[i] - y[i]);
  }
  TestResult t;
  if (d.empty()) return t;
  std::vector<double> mag(d.size());
  for (size_t i = 0; i < d.size(); ++i) mag[i] = std::abs(d[i]);
  const std::vector<double> r = Ranks(mag);
  double t_plus = 0, t_minus = 0;
  for (size_t i = 0; i < d.size(); ++i) (d[i] > 0 ? t_plus : t_minus) += r[i];
  t.statistic = std::min(t_plus, t_minus);
  const size_t n = d.size();
  const double ties = TieTerm(mag);
  if (n <= 50 && ties == 0) {
    // Exact: the number of subsets of {1..n} with each rank sum, counted by dynamic programming
    // (at most 2^50 subsets, exact in 64-bit integers).
    const size_t max_sum = n * (n + 1) / 2;
    std::vector<std::uint64_t> count(max_sum + 1, 0);
    count[0] = 1;
    for (size_t k = 1; k <= n; ++k) {
      for (size_t s = max_sum; s >= k; --s) count[s] += count[s - k];
    }
    const size_t stat = static_cast<size_t>(t.statistic);  // integer: no ties
    double below = 0;
    for (size_t s = 0; s <= stat; ++s) below += static_cast<double>(count[s]);
    t.p = std::min(1.0, 2 * below / std::ldexp(1.0, static_cast<int>(n)));
    t.exact = true;
    return t;
  }
  const double nd = static_cast<double>(n);
  const double mean = nd * (nd + 1) / 4;
  const double var = nd * (nd + 1) * (2 * nd + 1) / 24 - ties / 48;
  if (!(var > 0)) return t;
  t.z = (t.statistic - mean) / std::sqrt(var);
  t.p = std::min(1.0, 2 * NormalSf(std::abs(t.z)));
  return t;
}

std::vector<double> Holm(const std::vector<double>& p) {
  for (size_t i = 0; i < p.size(); ++i) {
    if (!(p[i] >= 0 && p[i] <= 1)) {
      throw std::invalid_argument("p-value [" + std::to_string(i) + "] = " + std::to_string(p[i]) +
                                  " is not in [0, 1]");
    }
  }
  std::vector<size_t> order(p.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) { return p[a] < p[b]; });
  std::vector<double> adj(p.size());
  double running = 0;
  const double m = static_cast<double>(p.size());
  for (size_t k = 0; k < order.size(); ++k) {
    running = std::max(running, std::min(1.0, (m - static_cast<double>(k)) * p[order[k]]));
    adj[order[k]] = running;
  }
  return adj;
}

double VarghaDelaneyA12(const std::vector<double>& x, const std::vector<double>& y) {
  RequireNonEmpty(x, "first sample");
  RequireNonEmpty(y, "second sample");
  RequireFinite(x, "first sample");
  RequireFinite(y, "second sample");
  double wins = 0;
  for (double a : x) {
    for (double b : y) wins += a > b ? 1.0 : a == b ? 0.5 : 0.0;
  }
  return wins / (static_cast<double>(x.size()) * static_cast<double>(y.size()));
}

}  // namespace stats
