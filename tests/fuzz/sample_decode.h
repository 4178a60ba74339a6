// The fuzz targets' view of services/transport/sample_decode.cc, which decodes a DDS sample of
// any topic type from its serialized bytes as a reader would on receipt. It lives in transport,
// the only code that includes dds headers; only the fuzz build compiles it (library
// transport_fuzz).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace transport {

// The types of idl/tuning.idl, in the order of the generated header.
size_t SampleTypeCount();
const char* SampleTypeName(size_t type);
// The serialized form (4-byte CDR header and body) of a sample whose fields are all zero or
// empty, in XCDR version 1 or 2: a seed for the fuzzer.
std::string EncodeEmptySample(size_t type, uint32_t xcdr_version);
// Decodes `bytes` as a serialized sample of `type`: false when Cyclone would refuse them; an
// accepted sample that does not serialize back to bytes that decode to the same sample aborts.
bool DecodeSampleBytes(size_t type, const unsigned char* bytes, size_t size);

}  // namespace transport
