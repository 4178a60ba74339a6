#include "parallel/thread_pool_evaluator.h"

#include <algorithm>
#include <stdexcept>

namespace parallel {

ThreadPool::ThreadPool(int threads) {
  if (threads < 1) throw std::invalid_argument("thread count must be >= 1, got " + std::to_string(threads));
  for (int i = 0; i < threads; ++i) workers_.emplace_back([this] { Loop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::ParallelFor(int n, const std::function<void(int)>& fn) {
  if (n <= 0) return;
  std::unique_lock<std::mutex> lock(mu_);
  job_ = &fn;
  next_ = 0;
  total_ = n;
  finished_ = 0;
  cv_.notify_all();
  done_cv_.wait(lock, [&] { return finished_ == total_; });
  job_ = nullptr;
}

void ThreadPool::Loop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [&] { return stop_ || (job_ != nullptr && next_ < total_); });
    if (stop_) return;
    const int i = next_++;
    const auto* fn = job_;
    lock.unlock();
    (*fn)(i);
    lock.lock();
    if (++finished_ == total_) done_cv_.notify_all();
  }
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
