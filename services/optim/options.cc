#include "optim/options.h"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <stdexcept>

#include "optim/registry.h"

namespace optim {
namespace {

// Messages name the fields as a job file spells them (idl/job.proto, OptimizerSpec).
[[noreturn]] void Fail(const std::string& msg) { throw std::invalid_argument(msg); }

void RequireIn(double v, bool ok, const char* field, const char* range) {
  if (!ok) Fail(std::string("optimizer.") + field + " must " + range + ", got " + Num(v));
}

}  // namespace

std::string Num(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.15g", v);
  if (std::strtod(buf, nullptr) != v) std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

const char* ScheduleName(DgwoaOptions::Schedule s) {
  switch (s) {
    case DgwoaOptions::Schedule::kLog:
      return "log";
    case DgwoaOptions::Schedule::kLinear:
      return "linear";
    case DgwoaOptions::Schedule::kLogLeaderMu:
      return "log-leader-mu";
  }
  return "?";
}

const char* ContractionName(ContractionOptions::Rule r) {
  switch (r) {
    case ContractionOptions::Rule::kLiteral:
      return "literal";
    case ContractionOptions::Rule::kGuarded:
      return "guarded";
    case ContractionOptions::Rule::kOff:
      return "off";
  }
  return "?";
}

const char* VelocityLimitName(PsoOptions::VelocityLimit v) {
  switch (v) {
    case PsoOptions::VelocityLimit::kAbsolute:
      return "absolute";
    case PsoOptions::VelocityLimit::kRangeFraction:
      return "range";
  }
  return "?";
}

void DgwoaOptions::Validate() const {
  RequireIn(kappa, std::isfinite(kappa) && kappa > 0, "dgwoa_kappa", "be positive");
  for (double w : fixed_weights) RequireIn(w, std::isfinite(w) && w >= 0, "dgwoa_fixed_weights", "be >= 0");
}

void PsoOptions::Validate() const {
  const double values[5] = {w_start, w_end, c1, c2, v_max};
  const char* fields[5] = {"pso_w_start", "pso_w_end", "pso_c1", "pso_c2", "pso_v_max"};
  for (int i = 0; i < 5; ++i) {
    RequireIn(values[i], std::isfinite(values[i]) && values[i] >= 0, fields[i], "be a finite number >= 0");
  }
  RequireIn(v_max, v_max > 0, "pso_v_max", "be positive");
  RequireIn(v_max_fraction, v_max_fraction > 0 && v_max_fraction <= 1, "pso_v_max_fraction", "lie in (0, 1]");
}

void CmaesOptions::Validate() const {
  RequireIn(sigma0, sigma0 > 0 && sigma0 <= 1, "cmaes_sigma0", "lie in (0, 1] (a fraction of each dimension's width)");
}

void EpsilonOptions::Validate() const {
  RequireIn(start, std::isfinite(start) && start >= 0, "epsilon_start", "be a finite number >= 0");
  RequireIn(until, until > 0 && until <= 1, "epsilon_until", "lie in (0, 1]");
}

void ContractionOptions::Validate() const {
  RequireIn(warmup, warmup >= 0 && warmup <= 1, "contraction_warmup", "lie in [0, 1]");
  RequireIn(expand_below, expand_below >= 0 && expand_below < 0.5, "contraction_expand_below",
            "lie in [0, 0.5) (contraction fires above 0.5)");
  RequireIn(factor, factor > 0 && factor <= 1, "contraction_factor", "lie in (0, 1]");
  RequireIn(min_fraction, min_fraction > 0 && min_fraction <= 1, "contraction_min_fraction", "lie in (0, 1]");
}

void OptimizerOptions::Validate() const {
  const AlgorithmInfo& info = FindAlgorithm(algorithm);
  if (population < info.min_population) {
    Fail("optimizer.population must be at least " + std::to_string(info.min_population) + " for " + info.name +
         info.population_note + ", got " + std::to_string(population));
  }
  if (generations < 0) Fail("optimizer.generations must be >= 0, got " + std::to_string(generations));
  RequireIn(start_spread, start_spread > 0 && start_spread <= 1, "start_spread", "lie in (0, 1] (a fraction of each width)");
  dgwoa.Validate();
  pso.Validate();
  cmaes.Validate();
  epsilon.Validate();
  contraction.Validate();
}

}  // namespace optim
