// Nonparametric statistics for comparing optimiser runs over seeds: rank tests (Mann-Whitney U,
// Wilcoxon signed-rank), Holm's step-down correction, the Vargha-Delaney A12 effect size, and
// median and quartiles. Samples must be finite: NaN or infinity throws std::invalid_argument.
//
// Conventions follow SciPy where it documents one, so results can be checked against it:
// mannwhitneyu(method="asymptotic", use_continuity=True), wilcoxon(zero_method="wilcox",
// correction=False; exact distribution when n <= 50 without ties or zeros), and numpy's default
// (linear) quantile.
#pragma once

#include <vector>

namespace stats {

// Mid-ranks (1-based; ties share the mean of the ranks they span), in the input's order.
std::vector<double> Ranks(const std::vector<double>& v);

// Linear-interpolation quantile (numpy's default, Hyndman-Fan type 7), q in [0, 1].
double Quantile(std::vector<double> v, double q);
double Median(const std::vector<double>& v);

struct Quartiles {
  double q1 = 0, median = 0, q3 = 0;
  double Iqr() const { return q3 - q1; }
};
Quartiles QuartilesOf(const std::vector<double>& v);

struct TestResult {
  double statistic = 0;  // U of the first sample (Mann-Whitney) or min(T+, T-) (Wilcoxon)
  double z = 0;          // the normal score used (0 when the exact distribution was used)
  double p = 1;          // two-sided
  bool exact = false;
};

// Two-sided Mann-Whitney U test of x against y (independent samples): normal approximation with
// the tie correction of the variance and a continuity correction of 0.5. Both samples non-empty.
TestResult MannWhitneyU(const std::vector<double>& x, const std::vector<double>& y);

// Two-sided Wilcoxon signed-rank test of the paired differences x[i] - y[i]. Zero differences are
// dropped (Wilcoxon's method). Exact null distribution when at most 50 differences remain and none
// tie; otherwise the normal approximation with the tie correction (no continuity correction).
// p = 1 when every difference is zero.
TestResult WilcoxonSignedRank(const std::vector<double>& x, const std::vector<double>& y);

// Holm's step-down adjusted p-values, in the input's order (family-wise error control).
std::vector<double> Holm(const std::vector<double>& p);

// Vargha-Delaney A12 = P(X > Y) + P(X = Y) / 2 for one draw from each sample. For a minimised
// objective, A12 < 0.5 means x tends to end lower (better) than y; 0.5 is no effect.
double VarghaDelaneyA12(const std::vector<double>& x, const std::vector<double>& y);

// Standard normal upper tail P(Z > z).
double NormalSf(double z);

}  // namespace stats
