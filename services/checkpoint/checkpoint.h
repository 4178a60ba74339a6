// The optimiser's state as bytes (tuner.v1.OptimizerState in idl/store.proto): what the job store
// keeps as a job's checkpoint, so that a restarted coordinator resumes the run where it stopped
// and proposes the very generation it would have proposed.
#pragma once

#include <string>

#include "optim/optimizer.h"

namespace checkpoint {

std::string EncodeState(const optim::OptimizerState& s);
// Throws std::invalid_argument for bytes that do not parse or whose arrays do not fit together
// (Optimizer::Restore checks the rest).
optim::OptimizerState DecodeState(const std::string& bytes);

}  // namespace checkpoint
