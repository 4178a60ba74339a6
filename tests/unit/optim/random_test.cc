// The optimisers' engine against the standard one it replaces: the same draws for a seed, and a
// state text each can read from the other at any position (a checkpoint taken with either
// continues identically with the other).
#include "optim/random.h"

#include <gtest/gtest.h>

#include <random>
#include <sstream>

namespace {

std::string StdText(const std::mt19937_64& e) {
  std::ostringstream os;
  os << e;
  return os.str();
}

TEST(Mt19937_64, GivesTheStandardEnginesDrawsForEverySeed) {
  for (uint64_t seed : {0ULL, 1ULL, 5489ULL, 42ULL, 0xffffffffffffffffULL}) {
    std::mt19937_64 expected(seed);
    optim::Mt19937_64 e(seed);
    for (int k = 0; k < 200000; ++k) ASSERT_EQ(e(), expected()) << "seed " << seed << ", draw " << k;
  }
  // The default seed is the standard's too.
  std::mt19937_64 expected;
  optim::Mt19937_64 e;
  EXPECT_EQ(e(), expected());
}

TEST(Mt19937_64, ItsStateTextIsTheStandardEnginesAtEveryPosition) {
  for (int drawn : {0, 1, 155, 311, 312, 313, 624, 1000}) {
    std::mt19937_64 s(7);
    optim::Mt19937_64 o(7);
    s.discard(drawn);
    for (int k = 0; k < drawn; ++k) o();
    ASSERT_EQ(o.Text(), StdText(s)) << "after " << drawn << " draws";

    // Each reads the other's text and goes on with the same draws.
    optim::Mt19937_64 from_std;
    ASSERT_TRUE(from_std.Read(StdText(s)));
    std::mt19937_64 from_ours;
    std::istringstream(o.Text()) >> from_ours;
    for (int k = 0; k < 700; ++k) {
      const uint64_t want = s();
      ASSERT_EQ(from_std(), want) << "after " << drawn << " + " << k;
      ASSERT_EQ(from_ours(), want);
      ASSERT_EQ(o(), want);
    }
  }
}

TEST(Mt19937_64, RefusesATextThatIsNotAState) {
  optim::Mt19937_64 e(3);
  const std::string good = e.Text();
  optim::Mt19937_64 other(4);
  EXPECT_FALSE(other.Read(""));
  EXPECT_FALSE(other.Read("1 2 3"));
  EXPECT_FALSE(other.Read(good.substr(0, good.rfind(' ')) + " 313"));  // position past the words
  EXPECT_FALSE(other.Read(good.substr(0, good.rfind(' ')) + " -1"));
  EXPECT_FALSE(other.Read(good.substr(0, good.rfind(' ')) + " x"));
  // Unchanged by the refusals.
  optim::Mt19937_64 fresh(4);
  for (int k = 0; k < 400; ++k) ASSERT_EQ(other(), fresh());
  EXPECT_TRUE(other.Read(good));
  for (int k = 0; k < 400; ++k) ASSERT_EQ(other(), e());
}

}  // namespace
