#include "optim/cmaes.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "optim/ranking.h"

namespace optim {
namespace {

[[noreturn]] void Fail(const std::string& msg) { throw std::invalid_argument(msg); }

Cmaes::Constants MakeConstants(int n, int lambda) {
  Cmaes::Constants k;
  const double dn = n;
  k.mu = lambda / 2;
  // Tutorial eq. (49): w_i' = ln((lambda + 1) / 2) - ln i for the mu best, normalised to sum 1.
  k.weights.resize(k.mu);
  for (int i = 0; i < k.mu; ++i) k.weights[i] = std::log((lambda + 1) / 2.0) - std::log(i + 1.0);
  k.weights /= k.weights.sum();
  k.mu_eff = 1.0 / k.weights.squaredNorm();
  // Tutorial Table 1 (the defaults): step-size control, cumulation, rank-one and rank-mu rates.
  k.c_sigma = (k.mu_eff + 2) / (dn + k.mu_eff + 5);
  k.d_sigma = 1 + 2 * std::max(0.0, std::sqrt((k.mu_eff - 1) / (dn + 1)) - 1) + k.c_sigma;
  k.c_c = (4 + k.mu_eff / dn) / (dn + 4 + 2 * k.mu_eff / dn);
  k.c_1 = 2 / ((dn + 1.3) * (dn + 1.3) + k.mu_eff);
  k.c_mu = std::min(1 - k.c_1, 2 * (k.mu_eff - 2 + 1 / k.mu_eff) / ((dn + 2) * (dn + 2) + k.mu_eff));
  k.chi_n = std::sqrt(dn) * (1 - 1 / (4 * dn) + 1 / (21 * dn * dn));  // E||N(0, I)||
  return k;
}

Eigen::Map<const Eigen::VectorXd> AsEigen(const Vector& v) { return {v.data(), static_cast<Eigen::Index>(v.size())}; }
Vector AsVector(const Eigen::VectorXd& v) { return Vector(v.data(), v.data() + v.size()); }

}  // namespace

Cmaes::Cmaes(const OptimizerOptions& options, Vector lower, Vector upper)
    : Algorithm("cmaes", options, std::move(lower), std::move(upper)) {
  const int n = dim();
  k_ = MakeConstants(n, options_.population);
  mean_ = Eigen::VectorXd::Constant(n, 0.5);
  for (int d = 0; d < n && !options_.start.empty(); ++d) {  // a warm start: the mean starts there
    const double width = upper_[d] - lower_[d];
    mean_[d] = width > 0 ? (options_.start[d] - lower_[d]) / width : 0.5;
  }
  p_sigma_ = Eigen::VectorXd::Zero(n);
  p_c_ = Eigen::VectorXd::Zero(n);
  sigma_ = options_.cmaes.sigma0;
  c_ = Eigen::MatrixXd::Identity(n, n);
  b_ = Eigen::MatrixXd::Identity(n, n);
  d_ = Eigen::VectorXd::Ones(n);
}

double Cmaes::Normal() {
  const double u1 = 1.0 - Uniform();  // (0, 1]: the logarithm is finite
  const double u2 = Uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

void Cmaes::Decompose() {
  // C is symmetric by construction; the solver reads its lower triangle.
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(c_);
  b_ = eig.eigenvectors();
  // Rounding can leave a tiny negative eigenvalue on a degenerate C: it is held at 0.
  d_ = eig.eigenvalues().cwiseMax(0.0).cwiseSqrt();
}

void Cmaes::Propose() {
  const int n = dim();
  const Box& box = state_.box;
  Eigen::VectorXd z(n);
  for (Vector& x : state_.positions) {
    for (int d = 0; d < n; ++d) z[d] = Normal();
    const Eigen::VectorXd u = mean_ + sigma_ * (b_ * d_.cwiseProduct(z));  // tutorial eqs. (38)-(40)
    for (int d = 0; d < n; ++d) {
      const double width = upper_[d] - lower_[d];
      x[d] = std::clamp(lower_[d] + u[d] * width, box.lower[d], box.upper[d]);
    }
  }
}

void Cmaes::Absorb(const std::vector<Evaluation>& evals) {
  const int n = dim(), lambda = static_cast<int>(evals.size());
  // The batch in the normalised coordinates, as sampled (after repair).
  std::vector<Eigen::VectorXd> u(lambda, Eigen::VectorXd(n));
  for (int i = 0; i < lambda; ++i) {
    for (int d = 0; d < n; ++d) {
      const double width = upper_[d] - lower_[d];
      u[i][d] = width > 0 ? (state_.positions[i][d] - lower_[d]) / width : 0.5;
    }
  }
  std::vector<int> order(lambda);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return BetterNow(evals[a], evals[b]); });

  // The best so far: the generation's best if it beats the one kept.
  const Member best{state_.positions[order[0]], evals[order[0]]};
  if (state_.leaders.empty() || BetterNow(best.eval, state_.leaders.front().eval)) state_.leaders = {best};

  // Recombination (tutorial eq. 41) and the steps of the mu best.
  const Eigen::VectorXd old_mean = mean_;
  std::vector<Eigen::VectorXd> y(k_.mu);
  mean_.setZero();
  for (int i = 0; i < k_.mu; ++i) {
    y[i] = (u[order[i]] - old_mean) / sigma_;
    mean_ += k_.weights[i] * u[order[i]];
  }
  const Eigen::VectorXd y_w = (mean_ - old_mean) / sigma_;

  // Step-size path with C^-1/2 = B D^-1 B^T (eq. 43); a zero eigenvalue gives no direction.
  const Eigen::VectorXd d_inv = d_.unaryExpr([](double v) { return v > 0 ? 1.0 / v : 0.0; });
  const Eigen::VectorXd c_inv_half_y = b_ * d_inv.cwiseProduct(b_.transpose() * y_w);
  p_sigma_ = (1 - k_.c_sigma) * p_sigma_ + std::sqrt(k_.c_sigma * (2 - k_.c_sigma) * k_.mu_eff) * c_inv_half_y;
  // h_sigma stalls the rank-one path while the step size is still growing fast (eq. 45's note).
  const double updates = state_.generation;  // this is update number `generation` of the run
  const double ps_norm = p_sigma_.norm();
  const bool h_sigma = ps_norm / std::sqrt(1 - std::pow(1 - k_.c_sigma, 2 * updates)) < (1.4 + 2 / (n + 1.0)) * k_.chi_n;
  p_c_ = (1 - k_.c_c) * p_c_ + (h_sigma ? std::sqrt(k_.c_c * (2 - k_.c_c) * k_.mu_eff) : 0.0) * y_w;  // eq. (45)

  // Covariance (eq. 47): rank-one and rank-mu updates.
  Eigen::MatrixXd rank_mu = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < k_.mu; ++i) rank_mu += k_.weights[i] * y[i] * y[i].transpose();
  const double delta_h = h_sigma ? 0.0 : k_.c_c * (2 - k_.c_c);
  c_ = (1 - k_.c_1 - k_.c_mu) * c_ + k_.c_1 * (p_c_ * p_c_.transpose() + delta_h * c_) + k_.c_mu * rank_mu;
  // Symmetric to the last bit (a + b is b + a); evaluated first, as the transpose reads c_ itself.
  c_ = (0.5 * (c_ + c_.transpose())).eval();

  // Step size (eq. 44).
  sigma_ *= std::exp((k_.c_sigma / k_.d_sigma) * (ps_norm / k_.chi_n - 1));
  Decompose();
}

Algorithm::Shape Cmaes::StateShape(const OptimizerState& s, bool) const {
  return Shape{0, 0, s.generation == 0 ? 0 : 1};
}

void Cmaes::SaveOwn(OptimizerState& s) const {
  s.arrays["mean"] = AsVector(mean_);
  s.arrays["sigma"] = {sigma_};
  s.arrays["p_sigma"] = AsVector(p_sigma_);
  s.arrays["p_c"] = AsVector(p_c_);
  s.arrays["covariance"] = Vector(c_.data(), c_.data() + c_.size());
}

void Cmaes::RestoreOwn(const OptimizerState& s) {
  const size_t n = static_cast<size_t>(dim());
  auto get = [&](const char* name, size_t size) -> const Vector& {
    auto it = s.arrays.find(name);
    if (it == s.arrays.end()) Fail(std::string("saved state has no '") + name + "' array");
    if (it->second.size() != size) {
      Fail(std::string("saved state has a '") + name + "' array of " + std::to_string(it->second.size()) +
           " values; expected " + std::to_string(size));
    }
    for (double v : it->second) {
      if (!std::isfinite(v)) Fail(std::string("saved state has a '") + name + "' array that is not finite");
    }
    return it->second;
  };
  if (s.arrays.size() != 5) Fail("saved state has " + std::to_string(s.arrays.size()) + " arrays; cmaes keeps 5");
  const Vector& mean = get("mean", n);
  const Vector& sigma = get("sigma", 1);
  const Vector& p_sigma = get("p_sigma", n);
  const Vector& p_c = get("p_c", n);
  const Vector& cov = get("covariance", n * n);
  if (!(sigma[0] > 0)) Fail("saved state has a step size that is not positive");
  const Eigen::Map<const Eigen::MatrixXd> c(cov.data(), static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  if (c != c.transpose()) Fail("saved state has a covariance that is not symmetric");
  mean_ = AsEigen(mean);
  sigma_ = sigma[0];
  p_sigma_ = AsEigen(p_sigma);
  p_c_ = AsEigen(p_c);
  c_ = c;
  Decompose();
}

}  // namespace optim
