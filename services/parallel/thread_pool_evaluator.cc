#include "parallel/thread_pool_evaluator.h"

#include <algorithm>
#include <stdexcept>

namespace parallel {

ThreadPool::ThreadPool(int threads) : tasks_(threads, [this](int& i) { (*job_)(i); }) {}

void ThreadPool::ParallelFor(int n, const std::function<void(int)>& fn) {
  if (n <= 0) return;
  job_ = &fn;  // read by the pool's threads only between the posts below and WaitIdle
  for (int i = 0; i < n; ++i) tasks_.Post(i);
  tasks_.WaitIdle();
  job_ = nullptr;
}

ThreadPoolEvaluator::ThreadPoolEvaluator(const optim::Problem& problem, int threads)
    : problem_(problem), pool_(threads) {}

std::vector<optim::Evaluation> ThreadPoolEvaluator::Evaluate(const std::vector<optim::Vector>& candidates) {
  std::vector<optim::Evaluation> out(candidates.size());
  const int n = static_cast<int>(candidates.size());
  // Slices of a multiple of eight keep the simulation's lockstep chunks full (eight lanes with
  // AVX-512, four with AVX2).
  const int slices = std::min(n, pool_.size() * 2);
  if (slices == 0) return out;
  int per = (n + slices - 1) / slices;
  per = (per + 7) / 8 * 8;
  const int count = (n + per - 1) / per;
  pool_.ParallelFor(count, [&](int s) {
    const int begin = s * per, end = std::min(n, begin + per);
    std::vector<optim::Vector> slice(candidates.begin() + begin, candidates.begin() + end);
    std::vector<optim::Evaluation> r;
    try {
      r = problem_.EvaluateBatch(slice);
    } catch (...) {
      r.assign(slice.size(), optim::Evaluation{0, 1, optim::EvalStatus::kFailed});
    }
    for (int i = begin; i < end; ++i) out[i] = r[i - begin];
  });
  return out;
}

}  // namespace parallel
