// reproduce: the reproduction report (docs/results.md) from the per-run data that
// deploy/reproduce.sh keeps; it runs nothing, so the report regenerates from the data alone.
#include <CLI/CLI.hpp>

#include <filesystem>

#include "common/guarded.h"
#include "reproduction/reproduction.h"

int main(int argc, char** argv) {
  CLI::App app{"Write the reproduction report from the kept per-run data (deploy/reproduce.sh runs the plan)."};
  std::string data, out, plan = "full";
  int seeds = 0;
  app.add_option("--data", data, "The plan's data folder (one folder per experiment)")->required();
  app.add_option("--out", out, "The report (Markdown); its pictures go to img/ beside it")->required();
  app.add_option("--plan", plan, "The plan's name: full or quick")->capture_default_str();
  app.add_option("--seeds", seeds, "Seeds per algorithm the plan runs (default: 30 full, 5 quick)");
  CLI11_PARSE(app, argc, argv);
  return common::Guarded("reproduce", [&] {
    if (plan != "full" && plan != "quick") throw std::invalid_argument("--plan must be full or quick, got '" + plan + "'");
    if (seeds <= 0) seeds = plan == "full" ? 30 : 5;
    // The per-run table goes into the data folder, beside the experiments' folders it is made from.
    reproduction::WriteReproductionReport(reproduction::ReadExperiments(data), plan, seeds, data, out,
                                          (std::filesystem::path(data) / "runs.csv").string());
    return 0;
  }, 2);
}
