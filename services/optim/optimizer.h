// An optimiser chosen by name at run time (pagmo2's type-erased `algorithm`): the algorithm the
// options name, built through the registry, behind a value that callers hold without knowing
// which it is. The algorithms themselves are optim::Algorithm's subclasses (gwo.h, dgwoa.h,
// pso.h, cmaes.h, listed in registry.cc); everything they promise is stated in algorithm.h.
#pragma once

#include <memory>

#include "optim/algorithm.h"
#include "optim/registry.h"

namespace optim {

class Optimizer {
 public:
  // Throws std::invalid_argument for invalid options or bounds (naming the value).
  Optimizer(const OptimizerOptions& options, Vector lower, Vector upper)
      : impl_(MakeAlgorithm(options, std::move(lower), std::move(upper))) {}

  Algorithm& algorithm() { return *impl_; }
  const Algorithm& algorithm() const { return *impl_; }

  const std::vector<Vector>& Ask() { return impl_->Ask(); }
  GenerationStats Tell(const std::vector<Evaluation>& evals) { return impl_->Tell(evals); }
  OptimizerState Save() const { return impl_->Save(); }
  void Restore(const OptimizerState& state) { impl_->Restore(state); }
  bool Finished() const { return impl_->Finished(); }
  int generation() const { return impl_->generation(); }
  std::uint64_t evaluations() const { return impl_->evaluations(); }
  int dim() const { return impl_->dim(); }
  const OptimizerOptions& options() const { return impl_->options(); }
  const Box& box() const { return impl_->box(); }
  const Box& bounds() const { return impl_->bounds(); }
  const Member* Best() const { return impl_->Best(); }
  int last_improvement_generation() const { return impl_->last_improvement_generation(); }

 private:
  std::unique_ptr<Algorithm> impl_;
};

}  // namespace optim
