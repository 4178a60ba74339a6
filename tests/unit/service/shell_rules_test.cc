// The coordinator shell's rules of time, in virtual time.
#include "service/shell_rules.h"

#include <gtest/gtest.h>

namespace service {
namespace {

using namespace std::chrono_literals;

const ShellClock::time_point kT0 = ShellClock::time_point{} + 1000s;

TEST(ShellRules, EveryIsDueAtOnceThenOncePerInterval) {
  Every e(500ms);
  EXPECT_TRUE(e.Due(kT0));
  EXPECT_FALSE(e.Due(kT0 + 1ms));
  EXPECT_FALSE(e.Due(kT0 + 499ms));
  EXPECT_TRUE(e.Due(kT0 + 500ms));
  // The interval runs from the last time it was due, not on a fixed grid.
  EXPECT_FALSE(e.Due(kT0 + 999ms));
  EXPECT_TRUE(e.Due(kT0 + 1700ms));
  EXPECT_FALSE(e.Due(kT0 + 2199ms));
  EXPECT_TRUE(e.Due(kT0 + 2200ms));
  // Done out of turn (a forced worker list): the next time is an interval after that.
  e.Restart(kT0 + 2500ms);
  EXPECT_FALSE(e.Due(kT0 + 2700ms));
  EXPECT_TRUE(e.Due(kT0 + 3000ms));
}

TEST(ShellRules, AServedResultLingersFromItsLastRequest) {
  ServedResults s(60s, 256);
  EXPECT_FALSE(s.Renew("a", kT0));  // not on the topic: it must be read from the store
  s.Served("a", kT0);
  EXPECT_TRUE(s.Expire(kT0 + 59s).empty());
  EXPECT_TRUE(s.Renew("a", kT0 + 59s));  // asked for again: another 60 s from now
  EXPECT_TRUE(s.Expire(kT0 + 118s).empty());
  EXPECT_EQ(s.Expire(kT0 + 119s), std::vector<std::string>{"a"});
  EXPECT_EQ(s.size(), 0u);
  EXPECT_FALSE(s.Renew("a", kT0 + 120s));
}

TEST(ShellRules, BeyondTheCapTheResultWhoseLingerEndsFirstGoes) {
  ServedResults s(60s, 3);
  s.Served("a", kT0);
  s.Served("b", kT0 + 1s);
  s.Served("c", kT0 + 2s);
  s.Renew("a", kT0 + 3s);  // a now ends last
  s.Served("d", kT0 + 4s);
  EXPECT_EQ(s.Expire(kT0 + 4s), std::vector<std::string>{"b"});
  EXPECT_EQ(s.size(), 3u);
  // Expired ones go first, then the cap; a cap below 1 holds one.
  ServedResults one(10s, 0);
  one.Served("x", kT0);
  one.Served("y", kT0 + 1s);
  one.Served("z", kT0 + 20s);
  EXPECT_EQ(one.Expire(kT0 + 20s), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(one.size(), 1u);
}

}  // namespace
}  // namespace service
