// The bytes of a DDS sample of every topic type, as a reader decodes them on receipt
// (services/transport/sample_decode.cc). The first byte picks the type (of however many the
// IDL has); the rest is the serialized sample: a 4-byte CDR header and the body.
#include <cstddef>
#include <cstdint>

#include "sample_decode.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  transport::DecodeSampleBytes(data[0] % transport::SampleTypeCount(), data + 1, size - 1);
  return 0;
}
