#include <google/protobuf/descriptor.h>
#include <google/protobuf/reflection.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "common/check.h"
#include "jobspec/jobspec.h"

namespace jobspec {
namespace {

[[noreturn]] void Fail(const std::string& field, const std::string& what, double v) {
  std::ostringstream os;
  os << field << " " << what << ", got " << v;
  throw std::invalid_argument(os.str());
}

// Offset of the first byte that breaks UTF-8 (RFC 3629: no overlongs, no surrogates, at most
// U+10FFFF), or npos.
size_t FirstInvalidUtf8(const std::string& s) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    const unsigned c = b[i];
    size_t len = 0;
    unsigned lo = 0x80, hi = 0xBF;
    if (c < 0x80) {
      ++i;
      continue;
    } else if (c >= 0xC2 && c <= 0xDF) {
      len = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
      len = 3;
      if (c == 0xE0) lo = 0xA0;
      if (c == 0xED) hi = 0x9F;
    } else if (c >= 0xF0 && c <= 0xF4) {
      len = 4;
      if (c == 0xF0) lo = 0x90;
      if (c == 0xF4) hi = 0x8F;
    } else {
      return i;
    }
    if (i + len > n) return i;
    if (b[i + 1] < lo || b[i + 1] > hi) return i;
    for (size_t k = 2; k < len; ++k) {
      if (b[i + k] < 0x80 || b[i + k] > 0xBF) return i;
    }
    i += len;
  }
  return std::string::npos;
}

void CheckString(const std::string& s, const std::string& field, size_t max_bytes) {
  if (s.size() > max_bytes) {
    throw std::invalid_argument(field + " is " + std::to_string(s.size()) + " bytes long; the limit is " +
                                std::to_string(max_bytes));
  }
  const size_t bad = FirstInvalidUtf8(s);
  if (bad != std::string::npos) {
    char hex[8];
    std::snprintf(hex, sizeof hex, "0x%02x", static_cast<unsigned char>(s[bad]));
    throw std::invalid_argument(field + " is not valid UTF-8 (byte " + hex + " at offset " + std::to_string(bad) + ")");
  }
}

}  // namespace

void CheckStrings(const google::protobuf::Message& m, const std::string& path, size_t max_bytes) {
  using google::protobuf::FieldDescriptor;
  const google::protobuf::Reflection* r = m.GetReflection();
  std::vector<const FieldDescriptor*> fields;
  r->ListFields(m, &fields);
  for (const FieldDescriptor* f : fields) {
    const std::string name = path.empty() ? f->name() : path + "." + f->name();
    if (f->type() == FieldDescriptor::TYPE_STRING) {
      if (f->is_repeated()) {
        for (int i = 0; i < r->FieldSize(m, f); ++i) {
          CheckString(r->GetRepeatedString(m, f, i), name + "[" + std::to_string(i) + "]", max_bytes);
        }
      } else {
        CheckString(r->GetString(m, f), name, max_bytes);
      }
    } else if (f->type() == FieldDescriptor::TYPE_MESSAGE) {
      if (f->is_repeated()) {
        for (int i = 0; i < r->FieldSize(m, f); ++i) {
          CheckStrings(r->GetRepeatedMessage(m, f, i), name + "[" + std::to_string(i) + "]", max_bytes);
        }
      } else {
        CheckStrings(r->GetMessage(m, f), name, max_bytes);
      }
    }
  }
}

uint64_t PreparedTableBytes(const quadsim::Scenario& s) {
  const uint64_t steps = static_cast<uint64_t>(std::max(0, s.NumSteps()));
  const uint64_t per_step = sizeof(quadsim::PreparedScenario::RefRow) + sizeof(std::int16_t);
  const uint64_t updates = steps / static_cast<uint64_t>(std::max(1, s.controller.control_divider)) + 1;
  const uint64_t noise = s.noise.Enabled() ? updates * 12 * sizeof(double) : 0;
  return steps * per_step + noise;
}

optim::OptimizerOptions ToOptimizerOptions(const tuner::v1::OptimizerSpec& o) {
  optim::OptimizerOptions opt;
  opt.algorithm = optim::ParseAlgorithm(o.algorithm().empty() ? "dgwoa" : o.algorithm());
  if (o.has_population()) {
    if (o.population() > 100000) Fail("optimizer.population", "must be <= 100000", o.population());
    opt.population = static_cast<int>(o.population());
  }
  if (o.has_generations()) {
    if (o.generations() > 1000000) Fail("optimizer.generations", "must be <= 1000000", o.generations());
    opt.generations = static_cast<int>(o.generations());
  }
  if (o.has_seed()) opt.seed = o.seed();
  if (o.dgwoa_schedule() == "linear") {
    opt.dgwoa.schedule = optim::DgwoaOptions::Schedule::kLinear;
  } else if (o.dgwoa_schedule() == "log-leader-mu") {
    opt.dgwoa.schedule = optim::DgwoaOptions::Schedule::kLogLeaderMu;
  } else if (!o.dgwoa_schedule().empty() && o.dgwoa_schedule() != "log") {
    throw std::invalid_argument("optimizer.dgwoa_schedule '" + o.dgwoa_schedule() +
                                "' is unknown; expected log, linear or log-leader-mu");
  }
  if (o.dgwoa_weights() == "fixed") {
    opt.dgwoa.weights = optim::DgwoaOptions::Weights::kFixed;
  } else if (!o.dgwoa_weights().empty() && o.dgwoa_weights() != "adaptive") {
    throw std::invalid_argument("optimizer.dgwoa_weights '" + o.dgwoa_weights() +
                                "' is unknown; expected adaptive or fixed");
  }
  if (o.has_dgwoa_kappa()) {
    if (opt.dgwoa.schedule != optim::DgwoaOptions::Schedule::kLog) {
      throw std::invalid_argument("optimizer.dgwoa_kappa is given but dgwoa_schedule is '" + o.dgwoa_schedule() +
                                  "'; kappa is used only by the log schedule");
    }
    opt.dgwoa.kappa = o.dgwoa_kappa();
  }
  if (o.has_pso_w_start()) opt.pso.w_start = o.pso_w_start();
  if (o.has_pso_w_end()) opt.pso.w_end = o.pso_w_end();
  if (o.has_pso_c1()) opt.pso.c1 = o.pso_c1();
  if (o.has_pso_c2()) opt.pso.c2 = o.pso_c2();
  if (o.pso_velocity_limit() == "range") {
    opt.pso.velocity_limit = optim::PsoOptions::VelocityLimit::kRangeFraction;
  } else if (o.pso_velocity_limit() == "absolute") {
    opt.pso.velocity_limit = optim::PsoOptions::VelocityLimit::kAbsolute;
  } else if (!o.pso_velocity_limit().empty()) {
    throw std::invalid_argument("optimizer.pso_velocity_limit '" + o.pso_velocity_limit() +
                                "' is unknown; expected absolute or range");
  }
  const bool range = opt.pso.velocity_limit == optim::PsoOptions::VelocityLimit::kRangeFraction;
  if (o.has_pso_v_max()) {
    if (range) {
      throw std::invalid_argument("optimizer.pso_v_max is given but pso_velocity_limit is 'range'; "
                                  "give pso_v_max_fraction instead");
    }
    opt.pso.v_max = o.pso_v_max();
  }
  if (o.has_pso_v_max_fraction()) {
    if (!range) {
      throw std::invalid_argument("optimizer.pso_v_max_fraction is given but pso_velocity_limit is '" +
                                  std::string(optim::VelocityLimitName(opt.pso.velocity_limit)) +
                                  "'; set pso_velocity_limit: \"range\"");
    }
    opt.pso.v_max_fraction = o.pso_v_max_fraction();
  }
  if (o.contraction() == "literal") {
    opt.contraction.rule = optim::ContractionOptions::Rule::kLiteral;
  } else if (o.contraction() == "guarded") {
    opt.contraction.rule = optim::ContractionOptions::Rule::kGuarded;
  } else if (o.contraction() == "off") {
    opt.contraction.rule = optim::ContractionOptions::Rule::kOff;
  } else if (!o.contraction().empty()) {
    throw std::invalid_argument("optimizer.contraction '" + o.contraction() +
                                "' is unknown; expected guarded, literal or off");
  }
  if (o.has_contraction_factor()) opt.contraction.factor = o.contraction_factor();
  if (o.has_contraction_min_fraction()) opt.contraction.min_fraction = o.contraction_min_fraction();
  if (o.has_contraction_expand_below()) {
    if (opt.contraction.rule != optim::ContractionOptions::Rule::kGuarded) {
      throw std::invalid_argument("optimizer.contraction_expand_below is given but contraction is '" +
                                  std::string(optim::ContractionName(opt.contraction.rule)) +
                                  "'; only the guarded rule expands");
    }
    opt.contraction.expand_below = o.contraction_expand_below();
  }
  if (o.has_contraction_warmup()) {
    if (opt.contraction.rule != optim::ContractionOptions::Rule::kGuarded) {
      throw std::invalid_argument("optimizer.contraction_warmup is given but contraction is '" +
                                  std::string(optim::ContractionName(opt.contraction.rule)) +
                                  "'; only the guarded rule has a warm-up");
    }
    opt.contraction.warmup = o.contraction_warmup();
  }
  if (o.has_cmaes_sigma0()) opt.cmaes.sigma0 = o.cmaes_sigma0();
  opt.start.assign(o.start().begin(), o.start().end());  // free or all values: ToTuningJob takes the free ones
  if (o.has_start_spread()) opt.start_spread = o.start_spread();
  if (o.has_epsilon_start()) opt.epsilon.start = o.epsilon_start();
  if (o.has_epsilon_until()) opt.epsilon.until = o.epsilon_until();
  opt.Validate();
  return opt;
}

void ResolveStart(const quadsim::TuningSpace& space, optim::OptimizerOptions& optimizer) {
  std::vector<double>& start = optimizer.start;
  if (start.empty()) return;
  const size_t free = static_cast<size_t>(space.NumFree());
  const size_t all = static_cast<size_t>(quadsim::kNumParams);
  if (start.size() == all && free != all) {
    std::vector<double> taken;
    for (int i : space.FreeIndices()) taken.push_back(start[static_cast<size_t>(i)]);
    start = std::move(taken);
  } else if (start.size() != free) {
    throw std::invalid_argument("optimizer.start has " + std::to_string(start.size()) + " values; the tuning space has " +
                                std::to_string(free) + " free parameters (or give all " +
                                std::to_string(all) + ")");
  }
  const std::vector<std::string> names = space.FreeNames();
  const std::vector<double> lo = space.FreeLower(), hi = space.FreeUpper();
  for (size_t d = 0; d < free; ++d) {
    if (!(start[d] >= lo[d] && start[d] <= hi[d])) {
      std::ostringstream os;
      os << "optimizer.start: " << names[d] << " = " << start[d] << " lies outside its range [" << lo[d] << ", "
         << hi[d] << "]; widen it with tuning { param { name: \"" << names[d] << "\" lower: ... upper: ... } }";
      throw std::invalid_argument(os.str());
    }
  }
}

namespace {

// The scenario's uncertainty { }, or nothing when it asks for no draws.
std::optional<tuning::Uncertainty> ToUncertainty(const tuner::v1::Uncertainty& pb, const std::string& field) {
  if (!pb.has_samples() || pb.samples() == 0) {
    if (pb.has_mass_pct() || pb.has_inertia_pct() || pb.has_thrust_coeff_pct() || pb.has_motor_tau_pct() ||
        pb.has_delay_periods() || pb.has_seed() || pb.has_cvar_alpha() || !pb.aggregate().empty()) {
      throw std::invalid_argument(field + ".samples is missing: give the number of plants to draw (1 to 1000)");
    }
    return std::nullopt;
  }
  tuning::Uncertainty u;
  u.mass_pct = pb.mass_pct();
  u.inertia_pct = pb.inertia_pct();
  u.thrust_coeff_pct = pb.thrust_coeff_pct();
  u.motor_tau_pct = pb.motor_tau_pct();
  u.delay_periods = static_cast<int>(std::min<uint32_t>(pb.delay_periods(), 1000));
  u.samples = static_cast<int>(std::min<uint32_t>(pb.samples(), 100000));
  if (pb.has_seed()) u.seed = pb.seed();
  try {
    u.aggregate = tuning::ParseDrawAggregate(pb.aggregate());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(field.substr(0, field.rfind('.') + 1) + e.what());
  }
  if (pb.has_cvar_alpha()) u.cvar_alpha = pb.cvar_alpha();
  u.Validate(field);
  return u;
}

// A drawn plant is a plant of the job: it must be valid and able to hover, as the nominal one is.
void ValidateDraw(const quadsim::Scenario& d, const std::string& field) {
  try {
    d.Validate();
    d.plant.RequireHoverAuthority();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(field + ".uncertainty: " + d.name + ": " + e.what() +
                                "; narrow the tolerances");
  }
}

}  // namespace

tuning::TuningJob ToTuningJob(const tuner::v1::JobSpec& pb, const JobLimits& limits) {
  CheckStrings(pb, "", limits.max_string_bytes);
  if (static_cast<uint64_t>(pb.scenario_size()) + static_cast<uint64_t>(pb.holdout_size()) > limits.max_scenarios) {
    Fail("scenario", "and holdout together must number at most " + std::to_string(limits.max_scenarios),
         pb.scenario_size() + pb.holdout_size());
  }
  tuning::TuningJob job;
  job.name = pb.name().empty() ? "job" : pb.name();
  if (pb.scenario_size() == 0) {
    throw std::invalid_argument("job.scenario is missing: give at least one scenario");
  }
  // The job's controller { } is every scenario's starting point (the controller is the design's,
  // not a scenario's); a scenario's own controller { } fields override it.
  quadsim::ControllerOptions controller;
  ApplyControllerOptions(pb.controller(), "", &controller);
  controller.Validate();
  for (int i = 0; i < pb.scenario_size(); ++i) {
    const std::string field = "scenario[" + std::to_string(i) + "]";
    const quadsim::Scenario nominal = ToScenario(pb.scenario(i), field, controller);
    const double w = pb.scenario(i).has_weight() ? pb.scenario(i).weight() : 1.0;
    if (!std::isfinite(w) || w < 0) Fail(field + ".weight", "must be >= 0", w);
    const std::optional<tuning::Uncertainty> u = ToUncertainty(pb.scenario(i).uncertainty(), field + ".uncertainty");
    if (!u) {
      job.scenarios.push_back(nominal);
      job.scenario_weights.push_back(w);
      continue;
    }
    if (job.scenarios.size() + static_cast<size_t>(u->samples) > limits.max_flown_scenarios) {
      Fail(field + ".uncertainty.samples", "would take the job's scenarios, with every draw, past the limit of " +
                                                 std::to_string(limits.max_flown_scenarios),
           u->samples);
    }
    tuning::DrawGroup g;
    g.name = nominal.name;
    g.first = static_cast<int>(job.scenarios.size());
    g.count = u->samples;
    g.aggregate = u->aggregate;
    g.cvar_alpha = u->cvar_alpha;
    job.groups.push_back(g);
    for (quadsim::Scenario& d : tuning::DrawScenarios(nominal, *u)) {
      ValidateDraw(d, field);
      job.scenarios.push_back(std::move(d));
      job.scenario_weights.push_back(w);
    }
  }
  if (pb.aggregate().empty() || pb.aggregate() == "sum") {
    job.aggregate = tuning::Aggregate::kWeightedSum;
  } else if (pb.aggregate() == "max") {
    job.aggregate = tuning::Aggregate::kMax;
  } else if (pb.aggregate() == "worst-k") {
    job.aggregate = tuning::Aggregate::kWorstMean;
  } else {
    throw std::invalid_argument("aggregate '" + pb.aggregate() + "' is unknown; expected sum, max or worst-k");
  }
  if (pb.has_worst_k()) {
    if (pb.worst_k() < 1 || static_cast<int>(pb.worst_k()) > pb.scenario_size()) {
      Fail("worst_k", "must lie in [1, number of scenarios = " + std::to_string(pb.scenario_size()) + "]",
           pb.worst_k());
    }
    job.worst_k = static_cast<int>(pb.worst_k());
  }
  for (int i = 0; i < pb.holdout_size(); ++i) {
    const std::string field = "holdout[" + std::to_string(i) + "]";
    const quadsim::Scenario nominal = ToScenario(pb.holdout(i), field, controller);
    const std::optional<tuning::Uncertainty> u = ToUncertainty(pb.holdout(i).uncertainty(), field + ".uncertainty");
    if (!u) {
      job.holdout.push_back(nominal);
      continue;
    }
    // Held-out draws are reported one by one (the spread of the tuned controller over them).
    for (quadsim::Scenario& d : tuning::DrawScenarios(nominal, *u)) {
      ValidateDraw(d, field);
      job.holdout.push_back(std::move(d));
    }
  }
  {
    const auto& ob = pb.objective();
    job.objective = tuning::ObjectiveSpec::Preset(ob.preset().empty() ? "engineering" : ob.preset());
    tuning::ObjectiveSpec& o = job.objective;
    // Each flight term's limit and penalty, by the field names of its row (tuning/objective.h).
    const google::protobuf::Reflection& fields = *ob.GetReflection();
    for (const tuning::FlightTerm& term : tuning::FlightTerms()) {
      for (auto [name, member] : {std::pair{term.limit_field, term.limit}, {term.penalty_field, term.penalty}}) {
        const google::protobuf::FieldDescriptor* f = ob.GetDescriptor()->FindFieldByName(name);
        TUNER_CHECK(f != nullptr && f->cpp_type() == google::protobuf::FieldDescriptor::CPPTYPE_DOUBLE &&
                        f->has_presence(),
                    "every objective term is an optional double of tuner.v1.Objective");
        if (fields.HasField(ob, f)) o.*member = fields.GetDouble(ob, f);
      }
    }
    if (ob.has_require_stable_hover()) o.require_stable_hover = ob.require_stable_hover();
    if (ob.has_stability_margin_per_s()) o.stability_margin_per_s = ob.stability_margin_per_s();
    if (ob.has_min_damping_ratio()) o.min_damping_ratio = ob.min_damping_ratio();
    if (ob.has_min_gain_margin_db()) o.min_gain_margin_db = ob.min_gain_margin_db();
    if (ob.has_min_phase_margin_deg()) o.min_phase_margin_deg = ob.min_phase_margin_deg();
    if (ob.has_min_delay_margin_ms()) o.min_delay_margin_ms = ob.min_delay_margin_ms();
    if (ob.has_min_disk_margin()) o.min_disk_margin = ob.min_disk_margin();
    if (ob.has_max_sensitivity_peak()) o.max_sensitivity_peak = ob.max_sensitivity_peak();
    o.Validate();
  }

  const auto& t = pb.tuning();
  try {
    job.space = quadsim::TuningSpace::Preset(t.preset().empty() ? "nlpid-gains" : t.preset());
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("tuning.preset: ") + e.what());
  }
  for (int i = 0; i < t.param_size(); ++i) {
    const auto& p = t.param(i);
    const int idx = quadsim::ParamIndex(p.name());
    if (idx < 0) {
      throw std::invalid_argument("tuning.param[" + std::to_string(i) + "].name '" + p.name() +
                                  "' is not a parameter (expected e.g. x.K11, phi.alpha2, psi.mu3)");
    }
    const quadsim::ParamSpec& cur = job.space.Spec(idx);
    if (p.has_lower() || p.has_upper()) {
      job.space.SetBounds(idx, p.has_lower() ? p.lower() : cur.lower, p.has_upper() ? p.upper() : cur.upper);
    }
    if (p.has_fixed()) job.space.Fix(idx, p.fixed());
    if (p.free()) {
      if (p.has_fixed()) {
        throw std::invalid_argument("tuning.param[" + std::to_string(i) + "] (" + p.name() +
                                    ") is both fixed and free");
      }
      job.space.Free(idx);
    }
  }
  job.space.Validate();
  if (job.space.NumFree() == 0) throw std::invalid_argument("tuning leaves no parameter free");
  job.require_certificate = t.require_certificate();

  job.optimizer = ToOptimizerOptions(pb.optimizer());
  ResolveStart(job.space, job.optimizer);

  const auto& term = pb.termination();
  if (term.has_max_evaluations()) job.termination.max_evaluations = term.max_evaluations();
  if (term.has_target_f()) job.termination.target_f = term.target_f();
  if (term.has_stall_generations()) job.termination.stall_generations = static_cast<int>(term.stall_generations());
  if (term.has_wall_clock_s()) job.termination.wall_clock_s = term.wall_clock_s();
  job.termination.Validate();
  if (pb.has_batch_size()) {
    if (pb.batch_size() == 0 || pb.batch_size() > 10000) Fail("batch_size", "must lie in 1..10000", pb.batch_size());
    job.batch_size = static_cast<int>(pb.batch_size());
  }

  if (pb.has_bench_sleep_ms()) {
    const double ms = pb.bench_sleep_ms();
    if (!(ms >= 0 && ms <= tuning::kMaxBenchSleepMs)) {
      std::ostringstream lim;
      lim << tuning::kMaxBenchSleepMs;
      Fail("bench_sleep_ms", "must lie in [0, " + lim.str() + "] (milliseconds per candidate; benchmark only)", ms);
    }
    job.bench_sleep_ms = ms;
  }

  // What the job costs: checked after validation, so that the numbers are the resolved ones.
  if (job.scenarios.size() + job.holdout.size() > limits.max_flown_scenarios) {
    Fail("scenario", "and holdout, with every uncertainty's draws, must number at most " +
                         std::to_string(limits.max_flown_scenarios),
         static_cast<double>(job.scenarios.size() + job.holdout.size()));
  }
  if (static_cast<uint32_t>(job.optimizer.population) > limits.max_population) {
    Fail("optimizer.population", "is above the limit of " + std::to_string(limits.max_population),
         job.optimizer.population);
  }
  uint64_t steps = 0, table_bytes = 0;
  for (const auto* list : {&job.scenarios, &job.holdout}) {
    for (const quadsim::Scenario& s : *list) table_bytes += PreparedTableBytes(s);
  }
  for (const quadsim::Scenario& s : job.scenarios) steps += static_cast<uint64_t>(s.NumSteps());
  if (steps > limits.max_steps_per_candidate) {
    Fail("scenario", "steps per candidate (t_final_s / dt_s summed over the scenarios) are above the limit of " +
                         std::to_string(limits.max_steps_per_candidate),
         static_cast<double>(steps));
  }
  if (table_bytes > limits.max_table_bytes) {
    Fail("scenario", "tables a worker would prepare (bytes) are above the limit of " +
                         std::to_string(limits.max_table_bytes),
         static_cast<double>(table_bytes));
  }
  double candidates = static_cast<double>(job.optimizer.population) * (job.optimizer.generations + 1.0);
  if (job.termination.max_evaluations) {
    candidates = std::min(candidates, static_cast<double>(*job.termination.max_evaluations));
  }
  if (candidates * static_cast<double>(steps) > limits.max_job_steps) {
    std::ostringstream lim;
    lim << limits.max_job_steps;
    Fail("job", "simulation steps (candidates x steps per candidate) are above the limit of " + lim.str(),
         candidates * static_cast<double>(steps));
  }
  return job;
}

}  // namespace jobspec
