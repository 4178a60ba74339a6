// A batch evaluator that splits a generation across a fixed pool of threads. Each thread scores a
// contiguous slice through the problem's batch entry point; results are placed by index, so the
// outcome is the serial evaluator's, whatever the thread count or scheduling.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "optim/problem.h"

namespace parallel {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;
  int size() const { return static_cast<int>(workers_.size()); }
  // Runs fn(i) for i in [0, n) on the pool and waits for all of them. fn must not throw.
  void ParallelFor(int n, const std::function<void(int)>& fn);

 private:
  void Loop();
  std::mutex mu_;
  std::condition_variable cv_, done_cv_;
  std::vector<std::thread> workers_;
  const std::function<void(int)>* job_ = nullptr;
  int next_ = 0, total_ = 0, finished_ = 0;
  bool stop_ = false;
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
