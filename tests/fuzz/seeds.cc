// Writes the generated seed corpora of the fuzz targets into DIR/<target>/ (tests/fuzz/run.sh):
// an empty sample of every DDS type in both XCDR versions, the JobSpecRecord of every example
// job, and checkpoints of the optimiser-state target's optimisers after 0 to 4 generations.
// The text targets are seeded from deploy/ directly.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "checkpoint/checkpoint.h"
#include "jobspec/jobspec.h"
#include "optimizer_state_configs.h"
#include "sample_decode.h"
#include "service.pb.h"

namespace {

void Write(const std::filesystem::path& file, const std::string& bytes) {
  std::filesystem::create_directories(file.parent_path());
  std::ofstream out(file, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + file.string());
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: fuzz_seeds OUT_DIR SOURCE_DIR\n");
    return 2;
  }
  const std::filesystem::path out = argv[1], source = argv[2];
  try {
    int n = 0;
    for (size_t t = 0; t < transport::SampleTypeCount(); ++t) {
      for (uint32_t xcdr : {1u, 2u}) {
        Write(out / "dds_sample" / (std::string(transport::SampleTypeName(t)) + "-xcdr" + std::to_string(xcdr)),
              std::string(1, static_cast<char>(t)) + transport::EncodeEmptySample(t, xcdr));
        ++n;
      }
    }
    for (const auto& dir : {"deploy/jobs", "tests/bench/jobs"}) {
      for (const auto& e : std::filesystem::directory_iterator(source / dir)) {
        tuner::v1::JobSpecRecord record;
        record.set_job_id("j" + e.path().stem().string());
        *record.mutable_spec() = jobspec::ParseJobText(jobspec::ReadFile(e.path().string()), e.path().string());
        Write(out / "job_spec_sample" / e.path().stem(), record.SerializeAsString());
        ++n;
      }
    }
    for (int c = 0; c < fuzz::kNumStateConfigs; ++c) {
      optim::Optimizer opt = fuzz::MakeOptimizer(fuzz::kStateConfigs[c]);
      for (int g = 0; g <= 4; ++g) {
        Write(out / "optimizer_state" / ("config" + std::to_string(c) + "-gen" + std::to_string(g)),
              std::string(1, static_cast<char>(c)) + checkpoint::EncodeState(opt.Save()));
        ++n;
        opt.Tell(fuzz::Score(opt.Ask()));
      }
    }
    std::printf("fuzz_seeds: %d seeds written to %s\n", n, out.c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz_seeds: %s\n", e.what());
    return 1;
  }
  return 0;
}
