// Ranking candidates: the feasibility rules of spec §9 (Better, in optim/problem.h) and their
// epsilon-level form (EpsilonOptions in optim/options.h), shared by every algorithm.
#pragma once

#include "optim/options.h"
#include "optim/problem.h"

namespace optim {

// The epsilon level at `progress` in [0, 1] of the run: start (1 - progress / until)^2 until
// `until`, 0 after it and whenever start is 0.
double EpsilonLevel(const EpsilonOptions& o, double progress);

// Better with a violation up to `epsilon` counted as feasible; Better itself at epsilon <= 0.
bool BetterAt(const Evaluation& a, const Evaluation& b, double epsilon);

}  // namespace optim
