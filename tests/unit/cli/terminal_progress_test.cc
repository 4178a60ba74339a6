#include "cli/terminal_progress.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <string>

namespace {

std::string Drain(std::FILE* f) {
  std::fflush(f);
  std::rewind(f);
  std::string s;
  char buf[512];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) s.append(buf, n);
  return s;
}

TEST(TerminalProgress, RedrawsOnlyOnChangeAndFitsTheWidth) {
  std::FILE* f = std::tmpfile();
  cli::TerminalProgress p(f, true, 50);
  p.Update(0.1, "gen 1/10");
  p.Update(0.1, "gen 1/10");
  p.Update(0.1, "gen 1/10");
  EXPECT_EQ(p.draws(), 1);
  p.Update(0.2, "gen 2/10  a long label that does not fit into fifty columns at all");
  EXPECT_EQ(p.draws(), 2);
  p.Finish();
  const std::string out = Drain(f);
  size_t start = 0;
  int frames = 0;
  while ((start = out.find('\r', start)) != std::string::npos) {
    const size_t end = out.find("\x1b[K", start);
    ASSERT_NE(end, std::string::npos);
    EXPECT_LT(end - start - 1, 50u) << out.substr(start, end - start);
    ++frames;
    start = end;
  }
  EXPECT_EQ(frames, 2);
  EXPECT_EQ(out.back(), '\n');
  std::fclose(f);
}

TEST(TerminalProgress, PlainModePrintsOneLinePerStepWithoutControlCodes) {
  std::FILE* f = std::tmpfile();
  cli::TerminalProgress p(f, false, 80, 25);
  for (int g = 0; g <= 100; ++g) p.Update(g / 100.0, "gen " + std::to_string(g));
  p.Finish();
  const std::string out = Drain(f);
  EXPECT_EQ(out.find('\r'), std::string::npos);
  EXPECT_EQ(out.find('\x1b'), std::string::npos);
  EXPECT_EQ(out, "  0.0% gen 0\n 25.0% gen 25\n 50.0% gen 50\n 75.0% gen 75\n100.0% gen 100\n");
  std::fclose(f);
}

}  // namespace

namespace {

TEST(TerminalProgress, NarrowTerminalsDropTheLastParts) {
  std::FILE* f = std::tmpfile();
  cli::TerminalProgress p(f, true, 50);
  p.Update(0.5, std::vector<std::string>{"gen 5/10", "evals 50/100", "0:03", "2 workers", "best f 1.5", "ETA 0:03"});
  std::fflush(f);
  std::rewind(f);
  char buf[256] = {0};
  const size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  const std::string out(buf, n);
  EXPECT_NE(out.find("gen 5/10  evals 50/100  0:03"), std::string::npos) << out;
  EXPECT_EQ(out.find("ETA"), std::string::npos) << out;
  EXPECT_LT(out.find("\x1b[K"), 51u) << out;
  std::fclose(f);
}

}  // namespace

namespace {

TEST(TerminalProgress, PlainModePrintsAStatusChangeAtOnce) {
  std::FILE* f = std::tmpfile();
  cli::TerminalProgress p(f, false, 80, 10);
  p.Update(0.11, std::vector<std::string>{"gen 11/100"}, "running");
  p.Update(0.12, std::vector<std::string>{"gen 12/100"}, "running");
  p.Update(0.12, std::vector<std::string>{"gen 12/100", "[coordinator lost]"}, "coordinator lost");
  p.Update(0.13, std::vector<std::string>{"gen 13/100"}, "running");
  p.Update(0.14, std::vector<std::string>{"gen 14/100"}, "running");
  std::fflush(f);
  std::rewind(f);
  char buf[512] = {0};
  const std::string out(buf, std::fread(buf, 1, sizeof buf - 1, f));
  EXPECT_EQ(out, " 11.0% gen 11/100\n 12.0% gen 12/100  [coordinator lost]\n 13.0% gen 13/100\n") << out;
  std::fclose(f);
}

}  // namespace
