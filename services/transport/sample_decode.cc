// The decoding of a received DDS sample from its bytes, for every type idlc generated from
// idl/tuning.idl, without a domain: what Cyclone does with a serialized payload before a reader
// sees it (check the CDR header, normalize the bytes, which validates every length and byte
// swaps; extract the key; deserialize into the C struct), through the same cdrstream functions of
// Cyclone 0.10.2. The fuzz targets of tests/fuzz drive it (declared in tests/fuzz/sample_decode.h).
//
// The list of types is read from the generated header at build time (idl_types.inc, see
// CMakeLists.txt), so a changed IDL is fuzzed as it is.
#include <dds/dds.h>
#include <dds/ddsi/ddsi_cdrstream.h>
#include <dds/ddsi/ddsi_serdata_default.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "tuning.h"

namespace transport {
namespace {

[[noreturn]] void Broken(const char* type, const char* what) {
  std::fprintf(stderr, "sample decoding of %s: %s\n", type, what);
  std::abort();
}

// A sertype built from a topic descriptor as dds_create_topic builds it (only the fields the
// cdrstream functions read); Cyclone's own constructor for it is not exported.
struct Codec {
  const char* name;
  const dds_topic_descriptor_t* desc;
  std::vector<ddsi_sertype_default_desc_key_t> keys;
  ddsi_sertype_default type{};

  Codec(const char* n, const dds_topic_descriptor_t* d) : name(n), desc(d) {
    for (uint32_t i = 0; i < d->m_nkeys; ++i) keys.push_back({d->m_keys[i].m_offset, d->m_keys[i].m_idx});
    type.type.size = d->m_size;
    type.type.align = d->m_align;
    type.type.flagset = d->m_flagset;
    type.type.keys.nkeys = d->m_nkeys;
    type.type.keys.keys = keys.empty() ? nullptr : keys.data();
    type.type.ops.nops = dds_stream_countops(d->m_ops, d->m_nkeys, d->m_keys);
    type.type.ops.ops = const_cast<uint32_t*>(d->m_ops);
    enum ddsi_sertype_extensibility ext;
    if (!dds_stream_extensibility(d->m_ops, &ext)) Broken(name, "no extensibility in the descriptor");
    type.encoding_format = ddsi_sertype_extensibility_enc_format(ext);
    type.write_encoding_version = CDR_ENC_VERSION_1;
    type.opt_size_xcdr1 = dds_stream_check_optimize(&type.type, CDR_ENC_VERSION_1);
    type.opt_size_xcdr2 = dds_stream_check_optimize(&type.type, CDR_ENC_VERSION_2);
  }
};

const std::vector<Codec>& Codecs() {
  static const std::vector<Codec> codecs = [] {
    std::vector<Codec> v;
#define TUNER_IDL_TYPE(t) v.emplace_back(#t, &t##_desc);
#include "idl_types.inc"
#undef TUNER_IDL_TYPE
    return v;
  }();
  return codecs;
}

struct SampleDeleter {
  const uint32_t* ops;
  void operator()(void* s) const {
    dds_stream_free_sample(s, ops);
    std::free(s);
  }
};
using SamplePtr = std::unique_ptr<void, SampleDeleter>;

// Serializes a sample (header and body) in the given XCDR version, little endian.
std::string Encode(const Codec& c, const void* sample, uint32_t xcdr_version) {
  dds_ostream_t os;
  dds_ostream_init(&os, 0, xcdr_version);
  if (!dds_stream_write_sample(&os, sample, &c.type)) Broken(c.name, "a decoded sample does not serialize");
  const uint16_t id = ddsi_sertype_get_native_enc_identifier(xcdr_version, c.type.encoding_format);
  std::string out(4, '\0');
  std::memcpy(out.data(), &id, 2);  // native order, as Cyclone writes the identifier
  out.append(reinterpret_cast<const char*>(os.m_buffer), os.m_index);
  dds_ostream_fini(&os);
  return out;
}

// Decodes header + body; returns the sample, or null when Cyclone would refuse the bytes.
SamplePtr Decode(const Codec& c, const unsigned char* bytes, size_t size, uint32_t* xcdr_version) {
  if (size < 4 || size > (size_t{1} << 30)) return SamplePtr(nullptr, {c.desc->m_ops});
  uint16_t id;
  std::memcpy(&id, bytes, 2);
  const uint16_t options = static_cast<uint16_t>((bytes[2] << 8) | bytes[3]);
  // The identifiers a reader accepts for user data (PL_CDR of XCDR1 is for discovery data only);
  // Cyclone refuses the others before it looks further.
  const uint16_t native = CDR_ENC_TO_NATIVE(id);
  if (native != CDR_LE && native != CDR2_LE && native != D_CDR2_LE && native != PL_CDR2_LE) {
    return SamplePtr(nullptr, {c.desc->m_ops});
  }
  const bool bswap = !CDR_ENC_IS_NATIVE(id);
  *xcdr_version = ddsi_sertype_enc_id_xcdr_version(native);
  if (ddsi_sertype_enc_id_enc_format(native) != c.type.encoding_format) return SamplePtr(nullptr, {c.desc->m_ops});
  const uint32_t pad = options & 3u;
  uint32_t body = static_cast<uint32_t>(size - 4);
  if (body < pad) return SamplePtr(nullptr, {c.desc->m_ops});
  body -= pad;
  // A private copy (normalize swaps in place) with kSlack zero bytes after the payload: Cyclone
  // 0.10.2's normalize accepts an XCDR2 sample whose last 8-byte member is cut short by up to 4
  // bytes, reports a size beyond the payload and, byte swapping, writes past it (a flaw of the
  // library, tests/fuzz/regressions/dds_sample/xcdr2-cut-last-member-*). The slack keeps that
  // inside this buffer, and such a sample counts as refused here, so that the fuzzer goes on to
  // look for what else there is.
  constexpr uint32_t kSlack = 8;
  std::unique_ptr<unsigned char[]> buf(new unsigned char[body + kSlack]());
  std::memcpy(buf.get(), bytes + 4, body);
  uint32_t actual = 0;
  if (!dds_stream_normalize(buf.get(), body, bswap, *xcdr_version, &c.type, false, &actual)) {
    return SamplePtr(nullptr, {c.desc->m_ops});
  }
  if (actual > body + kSlack) Broken(c.name, "normalize reports a size beyond its slack");
  if (actual > body) return SamplePtr(nullptr, {c.desc->m_ops});
  if (c.desc->m_nkeys > 0) {
    // The reader derives the instance key from the data.
    dds_istream_t is;
    dds_istream_init(&is, actual, buf.get(), *xcdr_version);
    dds_ostream_t key;
    dds_ostream_init(&key, 0, *xcdr_version);
    if (!dds_stream_extract_key_from_data(&is, &key, &c.type)) Broken(c.name, "normalized data has no key");
    dds_ostream_fini(&key);
    dds_istream_fini(&is);
  }
  SamplePtr sample(std::calloc(1, c.desc->m_size), {c.desc->m_ops});
  if (!sample) Broken(c.name, "out of memory");
  dds_istream_t is;
  dds_istream_init(&is, actual, buf.get(), *xcdr_version);
  dds_stream_read_sample(&is, sample.get(), &c.type);
  dds_istream_fini(&is);
  return sample;
}

}  // namespace

size_t SampleTypeCount() { return Codecs().size(); }

const char* SampleTypeName(size_t type) { return Codecs().at(type).name; }

std::string EncodeEmptySample(size_t type, uint32_t xcdr_version) {
  const Codec& c = Codecs().at(type);
  SamplePtr sample(std::calloc(1, c.desc->m_size), {c.desc->m_ops});
  return Encode(c, sample.get(), xcdr_version);
}

bool DecodeSampleBytes(size_t type, const unsigned char* bytes, size_t size) {
  const Codec& c = Codecs().at(type);
  uint32_t xcdr = 0;
  SamplePtr sample = Decode(c, bytes, size, &xcdr);
  if (!sample) return false;
  // What was accepted must survive a writer: serialize it, decode that, and serialize again to
  // the same bytes.
  const std::string once = Encode(c, sample.get(), xcdr);
  uint32_t xcdr2 = 0;
  SamplePtr again = Decode(c, reinterpret_cast<const unsigned char*>(once.data()), once.size(), &xcdr2);
  if (!again) Broken(c.name, "a re-serialized sample is refused");
  if (Encode(c, again.get(), xcdr2) != once) Broken(c.name, "a sample changes on a second round trip");
  return true;
}

}  // namespace transport
