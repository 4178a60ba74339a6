// Optimiser checkpoints (tuner.v1.OptimizerState, checkpoint::DecodeState) as the coordinator
// resumes a job from its store: decode, restore into the job's optimiser (Optimizer::Restore
// refuses a state that does not fit), and run on. The first byte picks the optimiser the state
// is restored into; the rest is the checkpoint. A restored optimiser must continue exactly as
// the one it was saved from.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <vector>

#include "fuzz_util.h"
#include "checkpoint/checkpoint.h"
#include "jobspec/jobspec.h"
#include "optim/optimizer.h"
#include "optimizer_state_configs.h"

extern "C" size_t LLVMFuzzerMutate(uint8_t* data, size_t size, size_t max_size);

namespace {

template <class T>
void EditRows(std::vector<T>& rows, std::minstd_rand& rng) {
  if (!rows.empty() && rng() % 2 == 0) {
    rows.erase(rows.begin() + rng() % rows.size());
  } else if (!rows.empty()) {
    rows.push_back(rows[rng() % rows.size()]);
  } else {
    rows.emplace_back();
  }
}

// Edits a decoded checkpoint the way a damaged or foreign one differs: a row or a member too
// many or too few, an array emptied, a counter or a box edge moved. Byte-level mutation rarely
// removes exactly one protobuf field, so half of the mutations are these.
bool EditState(optim::OptimizerState& s, std::minstd_rand& rng) {
  switch (rng() % 7) {
    case 0:
      EditRows(s.positions, rng);
      break;
    case 1:
      EditRows(s.velocities, rng);
      break;
    case 2:
      EditRows(s.pbest, rng);
      break;
    case 3:
      EditRows(s.leaders, rng);
      break;
    case 4:
      (rng() % 2 ? s.velocities.clear() : s.pbest.clear());
      break;
    case 5:
      s.generation += static_cast<int>(rng() % 5) - 2;
      s.last_improvement_generation += static_cast<int>(rng() % 5) - 2;
      break;
    default: {
      optim::Vector& edge = rng() % 2 ? s.box.lower : s.box.upper;
      if (edge.empty()) return false;
      edge[rng() % edge.size()] += static_cast<double>(rng() % 9) - 4.0;
    }
  }
  return true;
}


bool SameBits(const std::vector<optim::Vector>& a, const std::vector<optim::Vector>& b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i) {
    if (a[i].size() != b[i].size()) return false;
    for (size_t d = 0; d < a[i].size(); ++d) {
      if (std::memcmp(&a[i][d], &b[i][d], sizeof(double)) != 0) return false;
    }
  }
  return true;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const fuzz::StateConfig& cfg = fuzz::kStateConfigs[data[0] % fuzz::kNumStateConfigs];
  optim::Optimizer opt = fuzz::MakeOptimizer(cfg);
  try {
    optim::OptimizerState state = checkpoint::DecodeState(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
    state.awaiting_results = false;  // as the coordinator resumes: checkpoints are between generations
    opt.Restore(state);
  } catch (const std::invalid_argument&) {
    return 0;  // refused: the coordinator fails the job with this message
  }
  for (int k = 0; k < 2 && !opt.Finished(); ++k) {
    const std::vector<optim::Vector>& xs = opt.Ask();
    if (xs.size() != static_cast<size_t>(cfg.population)) fuzz::Broken("Ask() returned a batch of the wrong size");
    for (const auto& x : xs) {
      if (x.size() != static_cast<size_t>(cfg.dim)) fuzz::Broken("Ask() returned a candidate of the wrong dimension");
    }
    opt.Tell(fuzz::Score(xs));
  }
  if (opt.Finished()) return 0;
  // Save, store, load, restore: the copy proposes the same next batch, bit for bit.
  optim::Optimizer copy = fuzz::MakeOptimizer(cfg);
  try {
    copy.Restore(checkpoint::DecodeState(checkpoint::EncodeState(opt.Save())));
  } catch (const std::invalid_argument& e) {
    fuzz::Broken(std::string("a saved state is refused on restore: ") + e.what());
  }
  const std::vector<optim::Vector> a = opt.Ask();
  if (!SameBits(a, copy.Ask())) fuzz::Broken("a restored optimiser proposes a different batch");
  return 0;
}

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t* data, size_t size, size_t max_size, unsigned int seed) {
  std::minstd_rand rng(seed);
  if (size >= 1 && rng() % 2 == 0) {
    try {
      optim::OptimizerState s = checkpoint::DecodeState(std::string(reinterpret_cast<const char*>(data) + 1, size - 1));
      if (EditState(s, rng)) {
        const std::string bytes = checkpoint::EncodeState(s);
        if (bytes.size() + 1 <= max_size) {
          std::memcpy(data + 1, bytes.data(), bytes.size());
          return bytes.size() + 1;
        }
      }
    } catch (const std::invalid_argument&) {
    }
  }
  return LLVMFuzzerMutate(data, size, max_size);
}
