// A batch evaluator that splits a generation across a fixed pool of threads. Each thread scores a
// contiguous slice through the problem's batch entry point; results are placed by index, so the
// outcome is the serial evaluator's, whatever the thread count or scheduling.
#pragma once

#include <functional>
#include <vector>

#include "optim/problem.h"
#include "common/task_queue.h"

namespace parallel {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);
  int size() const { return tasks_.threads(); }
  // Runs fn(i) for i in [0, n) on the pool and waits for all of them. fn must not throw. One
  // ParallelFor at a time.
  void ParallelFor(int n, const std::function<void(int)>& fn);

 private:
  const std::function<void(int)>* job_ = nullptr;
  common::TaskQueue<int> tasks_;
};

class ThreadPoolEvaluator : public optim::BatchEvaluator {
 public:
  ThreadPoolEvaluator(const optim::Problem& problem, int threads);
  std::vector<optim::Evaluation> Evaluate(const std::vector<optim::Vector>& candidates) override;

 private:
  const optim::Problem& problem_;
  ThreadPool pool_;
};

}  // namespace parallel
