// The search-box contraction of spec §9 (ContractionOptions in optim/options.h), shared by every
// algorithm: after each generation the box the next one is proposed in may contract around alpha,
// grow back towards the original bounds, or re-centre a dimension on alpha.
#pragma once

#include <vector>

#include "optim/options.h"
#include "optim/problem.h"

namespace optim {

struct Box {
  Vector lower, upper;
};

struct BoxChange {
  bool contracted = false;
  bool expanded = false;  // kGuarded: grown, or a dimension re-centred
};

// Applies the rule to `box` (inside `bounds`) after batch number `proposed` (0: the initial one),
// proposed at `progress` of the run, was scored `evals`; `alpha` is the best after it.
BoxChange UpdateBox(const ContractionOptions& o, const Box& bounds, const Member& alpha,
                    const std::vector<Evaluation>& evals, int proposed, double progress, Box& box);

}  // namespace optim
