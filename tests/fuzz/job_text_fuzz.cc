// Job files (protobuf text, tuner.v1.JobSpec) as a client submits them: parse, validate
// (jobspec::ToTuningJob), and then what the coordinator and the workers do with an accepted job.
// A job the coordinator accepted must also be accepted by a worker from its binary form.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "jobspec/jobspec.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  tuner::v1::JobSpec pb;
  tuning::TuningJob job;
  try {
    pb = jobspec::ParseJobText(text, "job");
    job = jobspec::ToTuningJob(pb);
  } catch (const std::invalid_argument&) {
    return 0;  // refused with a message: the expected outcome for most inputs
  }
  // The coordinator publishes the spec in binary form; every worker decodes and validates it.
  tuner::v1::JobSpec wire;
  if (!wire.ParseFromString(pb.SerializeAsString())) fuzz::Broken("an accepted job does not survive its binary form");
  try {
    jobspec::ToTuningJob(wire);
  } catch (const std::invalid_argument& e) {
    fuzz::Broken(std::string("a worker refuses a job the coordinator accepted: ") + e.what());
  }
  fuzz::ExerciseJob(job);
  return 0;
}
