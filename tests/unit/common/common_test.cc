#include <gtest/gtest.h>

#include <stdexcept>
#include <string>

#include "common/guarded.h"
#include "common/strings.h"

namespace common {
namespace {

TEST(Guarded, ReturnsTheBodysCode) {
  EXPECT_EQ(Guarded("tool", [] { return 0; }), 0);
  EXPECT_EQ(Guarded("tool", [] { return 3; }), 3);
}

TEST(Guarded, ABadArgumentExitsWithTwoAndOneLineNamingTheTool) {
  testing::internal::CaptureStderr();
  const int rc = Guarded("tool", []() -> int { throw std::invalid_argument("--dt: '0' is not positive"); });
  EXPECT_EQ(rc, 2);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "tool: --dt: '0' is not positive\n");
}

TEST(Guarded, AnyOtherFailureExitsWithTheGivenCode) {
  testing::internal::CaptureStderr();
  EXPECT_EQ(Guarded("tool", []() -> int { throw std::runtime_error("disk full"); }), 1);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "tool: disk full\n");
  testing::internal::CaptureStderr();
  EXPECT_EQ(Guarded("tool", []() -> int { throw 42; }, 5), 5);
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "tool: unexpected error\n");
}

TEST(RequirePlainName, AcceptsLettersDigitsDashUnderscoreDotAndNamesWhatItRefuses) {
  EXPECT_NO_THROW(RequirePlainName("worker id", "rack-2_node.7"));
  EXPECT_NO_THROW(RequirePlainName("worker id", ""));
  for (const char* bad : {"w*", "a b", "x/y", "tag<", "caf\xc3\xa9"}) {
    try {
      RequirePlainName("worker id", bad);
      ADD_FAILURE() << bad;
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), std::string("worker id '") + bad + "': use letters, digits, '-', '_' and '.' only");
    }
  }
}

}  // namespace
}  // namespace common
