// Fingerprints that let the coordinator tell whether a worker scores a job exactly as the
// in-process problem would. A worker of another build (a changed kernel, other defaults, another
// objective) would give other bits, and the determinism of a job would be lost without a trace.
#pragma once

#include <string>

#include "tuning/tuning_problem.h"

namespace tuning {

// The scoring code of this build: a revision number raised by hand when scoring is changed on
// purpose, and the bits of a small canary evaluation (a 2-s helical flight of two fixed
// candidates through TuningProblem, with the default objective and space), so that a change
// nobody meant to make shows up too. The same on every x86-64 CPU: the kernel's variants give the
// same bits. Computed once per process (a few milliseconds). "s<revision>-<16 hex digits>".
const std::string& BuildFingerprint();

// The job as resolved (every default filled in) and the build that scores it: everything that
// decides a candidate's score (scenarios, plant, controller options, objective, aggregation,
// tuning space), not the optimiser's settings. 16 hex digits.
std::string JobFingerprint(const TuningJob& job);

}  // namespace tuning
