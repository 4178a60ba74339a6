// peer_pagmo: pagmo2's generational PSO (pagmo::pso_gen) and GWO (pagmo::gwo) on the project's
// tuning problem, in process, for the peer-comparison bench (run.sh). The fitness is the
// project's own TuningProblem (simulation and objective); only the optimiser and its evaluation
// path are pagmo's:
//   --bfe thread  pagmo::thread_bfe: pagmo calls fitness() once per candidate from its TBB threads
//                 (each call is the project's batch of one, i.e. the scalar kernel);
//   --bfe member  pagmo::member_bfe: pagmo hands the whole generation to the problem's
//                 batch_fitness(), which sends it through the project's thread-pool evaluator
//                 (the lockstep lanes, as the project's in-process runner does);
//   --bfe none    no batch evaluator: pagmo::gwo has none in pagmo 2.18 and calls fitness() one
//                 candidate at a time.
// pagmo handles no constraints here: the problem returns one number, peers::Penalised.
#include <CLI/CLI.hpp>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <pagmo/algorithm.hpp>
#include <pagmo/algorithms/gwo.hpp>
#include <pagmo/algorithms/pso_gen.hpp>
#include <pagmo/batch_evaluators/member_bfe.hpp>
#include <pagmo/batch_evaluators/thread_bfe.hpp>
#include <pagmo/bfe.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/threading.hpp>
#include <pagmo/types.hpp>

#ifdef PEERS_HAVE_TBB
#include <tbb/global_control.h>
#endif

#include "common/json_writer.h"
#include "parallel/thread_pool_evaluator.h"
#include "timed_problem.h"

namespace {

// The pagmo user-defined problem. pagmo copies problems and needs them default-constructible;
// every copy shares the one timed problem and the one thread pool.
struct QuadUdp {
  std::shared_ptr<const peers::TimedProblem> problem;
  std::shared_ptr<parallel::ThreadPoolEvaluator> pool;  // used by batch_fitness only

  pagmo::vector_double fitness(const pagmo::vector_double& x) const { return {peers::Penalised(problem->Evaluate(x))}; }

  // dvs: the candidates one after another (pagmo's layout); one fitness each, in order.
  pagmo::vector_double batch_fitness(const pagmo::vector_double& dvs) const {
    const size_t dim = static_cast<size_t>(problem->Dim());
    std::vector<optim::Vector> xs(dvs.size() / dim);
    for (size_t i = 0; i < xs.size(); ++i) xs[i].assign(dvs.begin() + i * dim, dvs.begin() + (i + 1) * dim);
    const std::vector<optim::Evaluation> e = pool->Evaluate(xs);
    pagmo::vector_double out(e.size());
    for (size_t i = 0; i < e.size(); ++i) out[i] = peers::Penalised(e[i]);
    return out;
  }

  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const {
    return {problem->Lower(), problem->Upper()};
  }
  // TuningProblem::Evaluate may be called concurrently (optim::Problem's contract).
  pagmo::thread_safety get_thread_safety() const { return pagmo::thread_safety::constant; }
  std::string get_name() const { return problem->Name(); }
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"pagmo2's PSO (pso_gen) or GWO on the project's tuning problem, timed; prints JSON."};
  std::string job_file, algorithm = "pso_gen", bfe_name = "thread";
  int threads = 2;
  app.add_option("--job", job_file, "Tuning job file; its optimizer's population, generations and seed are used")
      ->required();
  app.add_option("--algorithm", algorithm, "pso_gen or gwo")->capture_default_str();
  app.add_option("--bfe", bfe_name, "thread, member or none (gwo takes none)")->capture_default_str();
  app.add_option("--threads", threads, "Evaluation threads")->capture_default_str()->check(CLI::PositiveNumber);
  CLI11_PARSE(app, argc, argv);
  try {
    if (algorithm != "pso_gen" && algorithm != "gwo") {
      throw std::invalid_argument("--algorithm '" + algorithm + "' is unknown; expected pso_gen or gwo");
    }
    if (bfe_name != "thread" && bfe_name != "member" && bfe_name != "none") {
      throw std::invalid_argument("--bfe '" + bfe_name + "' is unknown; expected thread, member or none");
    }
    if (algorithm == "gwo" && bfe_name != "none") {
      throw std::invalid_argument("--bfe '" + bfe_name + "': pagmo::gwo has no batch evaluator; give --bfe none");
    }
#ifdef PEERS_HAVE_TBB
    tbb::global_control tbb_threads(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(threads));
#else
    if (bfe_name == "thread") std::fprintf(stderr, "peer_pagmo: built without TBB headers; thread_bfe uses every core\n");
#endif
    auto inner = std::make_shared<const tuning::TuningProblem>(peers::LoadJob(job_file));
    const optim::OptimizerOptions& o = inner->job().optimizer;
    if (o.generations < 1) throw std::invalid_argument("optimizer.generations must be at least 1");
    auto timed = std::make_shared<const peers::TimedProblem>(inner);
    QuadUdp udp{timed, std::make_shared<parallel::ThreadPoolEvaluator>(*timed, threads)};
    const pagmo::problem prob{udp};
    const unsigned seed = static_cast<unsigned>(o.seed);
    const auto pop_size = static_cast<pagmo::population::size_type>(o.population);
    // The project counts the initial population as its first generation (population x
    // generations evaluations); pagmo evaluates it when the population is made, then evolves.
    const unsigned gens = static_cast<unsigned>(o.generations - 1);

    const auto t0 = std::chrono::steady_clock::now();
    std::optional<pagmo::population> pop;
    if (bfe_name == "thread") {
      pop.emplace(prob, pagmo::bfe{pagmo::thread_bfe{}}, pop_size, seed);
    } else if (bfe_name == "member") {
      pop.emplace(prob, pagmo::bfe{pagmo::member_bfe{}}, pop_size, seed);
    } else {
      pop.emplace(prob, pop_size, seed);
    }
    pagmo::algorithm algo;
    if (algorithm == "pso_gen") {
      pagmo::pso_gen pso(gens);  // pagmo's defaults: constriction variant 5, lbest ring of 4
      pso.set_seed(seed);
      if (bfe_name == "thread") pso.set_bfe(pagmo::bfe{pagmo::thread_bfe{}});
      if (bfe_name == "member") pso.set_bfe(pagmo::bfe{pagmo::member_bfe{}});
      algo = pagmo::algorithm{pso};
    } else {
      algo = pagmo::algorithm{pagmo::gwo(gens, seed)};
    }
    *pop = algo.evolve(*pop);
    const double run_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    // The champion scored again, outside the clock and the count, for its f and violation.
    const pagmo::vector_double best_x = pop->champion_x();
    const optim::Evaluation best = inner->Evaluate(best_x);
    common::JsonWriter w;
    w.BeginObject();
    w.Field("algorithm", algorithm).Field("bfe", bfe_name).Field("threads", threads);
    w.Field("evaluations", static_cast<unsigned long long>(timed->evaluations()));
    w.Field("infeasible", static_cast<unsigned long long>(timed->infeasible()));
    w.Field("pagmo_fevals", static_cast<unsigned long long>(pop->get_problem().get_fevals()));
    w.Field("run_s", run_s).Field("sim_s", timed->sim_seconds());
    w.Field("champion_penalised_f", pop->champion_f()[0]);
    w.Field("f", best.f).Field("violation", best.violation).Field("feasible", best.Feasible());
    w.ArrayField("best_x", best_x);
    w.EndObject();
    std::cout << w.str() << "\n";
    return 0;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "peer_pagmo: %s\n", e.what());
    return 2;
  }
}
