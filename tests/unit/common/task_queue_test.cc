// The one task queue behind the worker's threads, the store's write-behind and the thread-pool
// evaluator: order, draining, hand-back of what has not started, and shutdown.
#include "common/task_queue.h"

#include <gtest/gtest.h>

#include <atomic>
#include <future>
#include <set>

namespace common {
namespace {

using namespace std::chrono_literals;

TEST(TaskQueue, OneThreadRunsItemsInTheOrderTheyCame) {
  std::vector<int> seen;
  {
    TaskQueue<int> q(1, [&](int& i) { seen.push_back(i); });
    for (int i = 0; i < 100; ++i) ASSERT_TRUE(q.Post(i));
    q.WaitIdle();
    EXPECT_EQ(seen.size(), 100u);
  }
  for (int i = 0; i < 100; ++i) EXPECT_EQ(seen[i], i);
}

TEST(TaskQueue, SeveralThreadsRunEveryItemOnce) {
  std::mutex mu;
  std::multiset<int> seen;
  std::set<std::thread::id> threads;
  TaskQueue<int> q(4, [&](int& i) {
    std::this_thread::sleep_for(1ms);
    std::lock_guard<std::mutex> lock(mu);
    seen.insert(i);
    threads.insert(std::this_thread::get_id());
  });
  EXPECT_EQ(q.threads(), 4);
  for (int i = 0; i < 200; ++i) q.Post(i);
  q.WaitIdle();
  ASSERT_EQ(seen.size(), 200u);
  for (int i = 0; i < 200; ++i) EXPECT_EQ(seen.count(i), 1u);
  EXPECT_GT(threads.size(), 1u);
}

// What a shutting-down worker does: the running item finishes, the unstarted ones come back, and
// nothing is accepted any more.
TEST(TaskQueue, UnstartedItemsComeBackAndAClosedQueueTakesNothing) {
  std::promise<void> release;
  std::shared_future<void> gate = release.get_future().share();
  std::atomic<int> started{0}, finished{0};
  TaskQueue<int> q(1, [&](int&) {
    ++started;
    gate.wait();
    ++finished;
  });
  for (int i = 0; i < 5; ++i) q.Post(i);
  while (started.load() == 0) std::this_thread::sleep_for(1ms);
  EXPECT_FALSE(q.WaitIdleFor(20ms));  // one is running
  q.Close();
  EXPECT_FALSE(q.Post(99));
  const std::deque<int> back = q.TakeUnstarted();
  EXPECT_EQ(back, (std::deque<int>{1, 2, 3, 4}));
  release.set_value();
  q.Join();
  EXPECT_EQ(started.load(), 1);
  EXPECT_EQ(finished.load(), 1);
}

TEST(TaskQueue, TheDestructorRunsWhatIsQueuedAndAZeroThreadQueueIsRefused) {
  std::atomic<int> ran{0};
  {
    TaskQueue<int> q(2, [&](int&) {
      std::this_thread::sleep_for(1ms);
      ++ran;
    });
    for (int i = 0; i < 20; ++i) q.Post(i);
  }
  EXPECT_EQ(ran.load(), 20);
  EXPECT_THROW(TaskQueue<int>(0, [](int&) {}), std::invalid_argument);
}

}  // namespace
}  // namespace common
