// The algorithms a job may name, in one list: the job-file parser, the validation of
// optimizer.population, the service and the contract test that every algorithm must pass
// (tests/unit/optim/algorithm_contract_test.cc) all read it. Adding an algorithm is a class
// behind optim::Algorithm and one entry here.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "optim/options.h"
#include "optim/problem.h"

namespace optim {

class Algorithm;

struct AlgorithmInfo {
  std::string name;             // as a job names it (optimizer.algorithm)
  int min_population;
  std::string population_note;  // why that minimum, for the message that refuses a smaller one
  std::string summary;          // one line, with the paper's equations
  std::unique_ptr<Algorithm> (*make)(const OptimizerOptions& options, Vector lower, Vector upper);
};

// In the order they are listed to users; the first is the default.
const std::vector<AlgorithmInfo>& Algorithms();
// Throws std::invalid_argument naming `name` and the known ones.
const AlgorithmInfo& FindAlgorithm(const std::string& name);
// The validated name (std::invalid_argument for an unknown one).
inline std::string ParseAlgorithm(const std::string& name) { return FindAlgorithm(name).name; }
// The algorithm options.algorithm names, with these options and bounds (std::invalid_argument
// for invalid ones).
std::unique_ptr<Algorithm> MakeAlgorithm(const OptimizerOptions& options, Vector lower, Vector upper);

}  // namespace optim
