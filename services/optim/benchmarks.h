// The classic benchmark functions F1-F23 of Mirjalili et al. 2014 (Tables 1-3): unimodal F1-F7,
// multimodal F8-F13 (dimension 30 by default), fixed-dimension multimodal F14-F23.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "optim/problem.h"

namespace optim {

struct BenchmarkInfo {
  std::string name;     // "F1" ... "F23"
  int default_dim;
  bool fixed_dim;       // F14-F23
  double lower, upper;  // the same range on every axis
  double f_min;         // known minimum (F8: -418.9829 * dim)
};

std::vector<BenchmarkInfo> BenchmarkList();
// The shifted and rotated forms "F1sr" ... "F13sr" (not F8, whose minimum lies on the box edge's
// side of an unbounded function): F(x) = f(x* + R (x - o)), minimum f_min at a shift o inside the
// box, R a fixed random rotation per function. MakeBenchmark builds them by these names.
std::vector<std::string> ShiftedRotatedNames();
// `dim` 0 takes the default; a fixed-dimension function refuses another. Throws
// std::invalid_argument for an unknown name or a bad dimension.
std::unique_ptr<Problem> MakeBenchmark(const std::string& name, int dim = 0);

}  // namespace optim
