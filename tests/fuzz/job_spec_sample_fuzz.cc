// The record of a JobSpec sample (binary tuner.v1.JobSpecRecord, idl/service.proto) as a worker
// handles it on receipt: parse, validate the spec, prepare the scenarios' tables
// (services/service/worker.cc, Worker::HandleSpecs), and score a candidate as it would score a
// request.
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_util.h"
#include "jobspec/jobspec.h"
#include "service.pb.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  tuner::v1::JobSpecRecord record;
  if (!record.ParseFromArray(data, static_cast<int>(size))) return 0;
  tuning::TuningJob job;
  try {
    job = jobspec::ToTuningJob(record.spec());
  } catch (const std::invalid_argument&) {
    return 0;
  }
  fuzz::ExerciseJob(job);
  return 0;
}
