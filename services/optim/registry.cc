#include "optim/registry.h"

#include <stdexcept>

#include "optim/cmaes.h"
#include "optim/dgwoa.h"
#include "optim/gwo.h"
#include "optim/pso.h"

namespace optim {
namespace {

template <typename A>
std::unique_ptr<Algorithm> Make(const OptimizerOptions& options, Vector lower, Vector upper) {
  return std::make_unique<A>(options, std::move(lower), std::move(upper));
}

}  // namespace

const std::vector<AlgorithmInfo>& Algorithms() {
  static const std::vector<AlgorithmInfo> kAll = {
      {"dgwoa", 4, " (three leaders and one follower)",
       "Diversified Grey Wolf Optimizer: log convergence factor and distance-adaptive leader weights (eqs. 22-26)",
       Make<Dgwoa>},
      {"gwo", 4, " (three leaders and one follower)", "Grey Wolf Optimizer (eqs. 14-21)", Make<Gwo>},
      {"pso", 2, "", "particle swarm with a falling inertia weight (eqs. 12-13)", Make<Pso>},
      {"cmaes", 4, " (two parents or more recombine)",
       "CMA-ES (Hansen 2016): covariance matrix adaptation with the tutorial's default constants", Make<Cmaes>},
  };
  return kAll;
}

const AlgorithmInfo& FindAlgorithm(const std::string& name) {
  const auto& all = Algorithms();
  std::string known;
  for (size_t i = 0; i < all.size(); ++i) {
    if (all[i].name == name) return all[i];
    known += (i == 0 ? "" : i + 1 == all.size() ? " or " : ", ") + all[i].name;
  }
  throw std::invalid_argument("optimizer.algorithm '" + name + "' is unknown; expected " + known);
}

std::unique_ptr<Algorithm> MakeAlgorithm(const OptimizerOptions& options, Vector lower, Vector upper) {
  return FindAlgorithm(options.algorithm).make(options, std::move(lower), std::move(upper));
}

}  // namespace optim
