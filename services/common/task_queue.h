// A fixed set of threads taking items from one FIFO queue and running each through one handler
// (with one thread, strictly in order). It is the services' one runtime primitive for background
// work: a worker's evaluation threads, the store's write-behind and the thread-pool evaluator are
// each one of these, so that posting, draining, handing back and shutdown have one
// implementation and one test.
#pragma once

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace common {

template <class T>
class TaskQueue {
 public:
  // `run` is called on the queue's threads, one item at a time per thread; it must not throw.
  TaskQueue(int threads, std::function<void(T&)> run) : run_(std::move(run)) {
    if (threads < 1) throw std::invalid_argument("thread count must be >= 1, got " + std::to_string(threads));
    for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { Loop(); });
  }
  // Closes the queue; the threads finish what is queued and are joined.
  ~TaskQueue() { Join(); }
  TaskQueue(const TaskQueue&) = delete;
  TaskQueue& operator=(const TaskQueue&) = delete;

  int threads() const { return static_cast<int>(threads_.size()); }

  // Queues an item; false (and the item is not taken) once the queue is closed.
  bool Post(T item) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (closed_) return false;
      queue_.push_back(std::move(item));
    }
    cv_.notify_one();
    return true;
  }
  // Removes and returns the items no thread has started, oldest first.
  std::deque<T> TakeUnstarted() {
    std::deque<T> out;
    {
      std::lock_guard<std::mutex> lock(mu_);
      out.swap(queue_);
    }
    idle_cv_.notify_all();
    return out;
  }
  // No more items are accepted; the threads end once the queue is empty.
  void Close() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      closed_ = true;
    }
    cv_.notify_all();
  }
  // Close(), then waits for the threads to end. Idempotent.
  void Join() {
    Close();
    for (auto& t : threads_) {
      if (t.joinable()) t.join();
    }
  }
  // Waits until the queue is empty and no item is running.
  void WaitIdle() {
    std::unique_lock<std::mutex> lock(mu_);
    idle_cv_.wait(lock, [&] { return queue_.empty() && running_ == 0; });
  }
  bool WaitIdleFor(std::chrono::milliseconds timeout) {
    std::unique_lock<std::mutex> lock(mu_);
    return idle_cv_.wait_for(lock, timeout, [&] { return queue_.empty() && running_ == 0; });
  }

 private:
  void Loop() {
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      cv_.wait(lock, [&] { return closed_ || !queue_.empty(); });
      if (queue_.empty()) return;  // closed and drained
      T item = std::move(queue_.front());
      queue_.pop_front();
      ++running_;
      lock.unlock();
      run_(item);
      lock.lock();
      if (--running_ == 0 && queue_.empty()) idle_cv_.notify_all();
    }
  }

  std::function<void(T&)> run_;
  std::mutex mu_;
  std::condition_variable cv_, idle_cv_;
  std::deque<T> queue_;
  int running_ = 0;
  bool closed_ = false;
  std::vector<std::thread> threads_;  // last: started once everything above exists
};

}  // namespace common
