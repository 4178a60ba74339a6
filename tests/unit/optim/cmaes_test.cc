// What only CMA-ES does (the contract test holds it to what every algorithm does): the tutorial's
// constants, the distribution's updates, and its own part of a checkpoint.
#include "optim/cmaes.h"

#include <gtest/gtest.h>

#include <cmath>

#include "../test_util.h"
#include "optim/benchmarks.h"
#include "optim/run.h"
#include "runs.h"

namespace optim {
namespace {

using testing::Options;

// Hansen's tutorial, Table 1, for n = 10 and lambda = 4 + floor(3 ln 10) = 10.
TEST(Cmaes, TheConstantsAreTheTutorialsDefaults) {
  const Cmaes c(Options("cmaes", 1, 10, 5), Vector(10, -1.0), Vector(10, 1.0));
  const Cmaes::Constants& k = c.constants();
  ASSERT_EQ(k.mu, 5);
  EXPECT_NEAR(k.weights.sum(), 1.0, 1e-15);
  for (int i = 1; i < k.mu; ++i) EXPECT_LT(k.weights[i], k.weights[i - 1]);
  // w_i proportional to ln(5.5) - ln(i): mu_eff = 1 / sum w_i^2.
  double raw[5], sum = 0;
  for (int i = 0; i < 5; ++i) sum += raw[i] = std::log(5.5) - std::log(i + 1.0);
  double sq = 0;
  for (double r : raw) sq += (r / sum) * (r / sum);
  EXPECT_NEAR(k.mu_eff, 1 / sq, 1e-12);
  EXPECT_NEAR(k.mu_eff, 3.16730, 1e-5);
  EXPECT_NEAR(k.c_sigma, (k.mu_eff + 2) / (10 + k.mu_eff + 5), 1e-15);
  EXPECT_NEAR(k.c_c, (4 + k.mu_eff / 10) / (10 + 4 + 2 * k.mu_eff / 10), 1e-15);
  EXPECT_NEAR(k.c_1, 2 / (11.3 * 11.3 + k.mu_eff), 1e-15);
  EXPECT_NEAR(k.c_mu, std::min(1 - k.c_1, 2 * (k.mu_eff - 2 + 1 / k.mu_eff) / (144 + k.mu_eff)), 1e-15);
  EXPECT_NEAR(k.d_sigma, 1 + k.c_sigma, 1e-15);  // mu_eff < n + 2: the max term is 0
  EXPECT_NEAR(k.chi_n, std::sqrt(10.0) * (1 - 1 / 40.0 + 1 / 2100.0), 1e-15);
  // The same constants as numbers (worked out by hand from Table 1), so that a slip in the
  // formulas above and in the code alike is caught.
  EXPECT_NEAR(k.c_sigma, 0.284429, 1e-6);
  EXPECT_NEAR(k.d_sigma, 1.284429, 1e-6);
  EXPECT_NEAR(k.c_c, 0.294990, 1e-6);
  EXPECT_NEAR(k.c_1, 0.0152838, 1e-7);
  EXPECT_NEAR(k.c_mu, 0.0201543, 1e-7);
}

// On the sphere the mean walks to the optimum and the step size shrinks with the distance; the
// covariance stays symmetric and positive definite.
TEST(Cmaes, TheDistributionClosesInOnTheSphere) {
  auto f = MakeBenchmark("F1", 10);
  SerialEvaluator ev(*f);
  Cmaes c(Options("cmaes", 3, 10, 300), f->Lower(), f->Upper());
  const double sigma0 = c.sigma();
  while (!c.Finished()) c.Tell(ev.Evaluate(c.Ask()));
  EXPECT_LT(c.Best()->eval.f, 1e-8);
  EXPECT_LT(c.sigma(), 1e-3 * sigma0);
  for (int d = 0; d < 10; ++d) EXPECT_NEAR(c.mean()[d], 0.5, 1e-4);  // the optimum, x = 0, is the box's centre
  EXPECT_TRUE(c.covariance().isApprox(c.covariance().transpose(), 0));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(c.covariance());
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
}

// An ill-conditioned ellipsoid: the covariance learns the scales (its eigenvalues spread by orders
// of magnitude), which is what makes CMA-ES solve it where the fixed-step wolves stall.
TEST(Cmaes, TheCovarianceLearnsAnIllConditionedEllipsoid) {
  class Ellipsoid : public Problem {
   public:
    std::string Name() const override { return "ellipsoid"; }
    int Dim() const override { return 6; }
    Vector Lower() const override { return Vector(6, -5.0); }
    Vector Upper() const override { return Vector(6, 5.0); }
    Evaluation Evaluate(const Vector& x) const override {
      double f = 0;
      for (int d = 0; d < 6; ++d) f += std::pow(1e4, d / 5.0) * (x[d] - 1) * (x[d] - 1);
      return {f, 0, EvalStatus::kOk};
    }
  } e;
  SerialEvaluator ev(e);
  Cmaes c(Options("cmaes", 2, 8, 400), e.Lower(), e.Upper());
  while (!c.Finished()) c.Tell(ev.Evaluate(c.Ask()));
  EXPECT_LT(c.Best()->eval.f, 1e-6);
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(c.covariance());
  EXPECT_GT(eig.eigenvalues().maxCoeff() / eig.eigenvalues().minCoeff(), 100.0);
}

TEST(Cmaes, ACheckpointOfAnotherShapeIsRefusedAndBadOptionsNamed) {
  auto f = MakeBenchmark("F1", 3);
  SerialEvaluator ev(*f);
  Cmaes c(Options("cmaes", 1, 6, 10), f->Lower(), f->Upper());
  for (int g = 0; g < 3; ++g) c.Tell(ev.Evaluate(c.Ask()));
  const OptimizerState good = c.Save();
  ASSERT_EQ(good.arrays.size(), 5u);
  auto refused = [&](void (*edit)(OptimizerState&)) {
    OptimizerState bad = good;
    edit(bad);
    Cmaes target(Options("cmaes", 1, 6, 10), f->Lower(), f->Upper());
    return testutil::ErrorOf([&] { target.Restore(bad); });
  };
  EXPECT_NE(refused([](OptimizerState& s) { s.arrays.erase("covariance"); }).find("arrays"), std::string::npos);
  EXPECT_NE(refused([](OptimizerState& s) { s.arrays["mean"].pop_back(); }).find("'mean' array of 2 values"),
            std::string::npos);
  EXPECT_NE(refused([](OptimizerState& s) { s.arrays["sigma"][0] = -1; }).find("step size"), std::string::npos);
  EXPECT_NE(refused([](OptimizerState& s) { s.arrays["covariance"][1] += 1; }).find("not symmetric"), std::string::npos);
  EXPECT_NE(refused([](OptimizerState& s) { s.arrays["p_c"][0] = NAN; }).find("not finite"), std::string::npos);
  // Another algorithm's state is refused too: the wolves keep no arrays.
  OptimizerOptions wolves = Options("gwo", 1, 6, 10);
  Optimizer gwo(wolves, f->Lower(), f->Upper());
  OptimizerState foreign = gwo.Save();
  foreign.arrays["mean"] = {0, 0, 0};
  EXPECT_NE(testutil::ErrorOf([&] { gwo.Restore(foreign); }).find("that gwo does not keep"), std::string::npos);
  OptimizerOptions o = Options("cmaes");
  o.cmaes.sigma0 = 0;
  EXPECT_NE(testutil::ErrorOf([&] { o.Validate(); }).find("optimizer.cmaes_sigma0 must lie in (0, 1]"), std::string::npos);
}

}  // namespace
}  // namespace optim
