#include "transport/bus.h"

#include <dds/dds.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <thread>

#include "common/strings.h"
#include "tuning.h"

namespace transport {
namespace {

// A participant's GUID as 32 hex digits (WriterIdentity::participant).
std::string ParticipantHex(const dds_guid_t& g) {
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (int k = 0; k < 16; ++k) {
    out += kHex[g.v[k] >> 4];
    out += kHex[g.v[k] & 15];
  }
  return out;
}

int32_t Check(dds_return_t rc, const char* what) {
  if (rc < 0) throw Error(std::string(what) + ": " + dds_strretcode(rc), rc);
  return rc;
}

dds_duration_t ToDds(Millis ms) { return DDS_MSECS(ms.count()); }

// Destructors cannot throw; a failed delete is still reported.
void DeleteEntity(dds_entity_t e, const char* what) {
  if (e <= 0) return;
  const dds_return_t rc = dds_delete(e);
  if (rc < 0 && rc != DDS_RETCODE_ALREADY_DELETED) {
    std::fprintf(stderr, "transport: dds_delete(%s): %s\n", what, dds_strretcode(rc));
  }
}

// ---- QoS per topic (docs/service.md explains each choice) ----------------------------------

enum class Kind {
  kDurableState,  // reliable, transient-local, keep-last 1 per instance: late joiners get it
  kStream,        // reliable, volatile, keep-all: every request and result, none dropped
};

struct QosDeleter {
  void operator()(dds_qos_t* q) const { dds_delete_qos(q); }
};
using QosPtr = std::unique_ptr<dds_qos_t, QosDeleter>;

QosPtr MakeQos(Kind kind) {
  QosPtr q(dds_create_qos());
  dds_qset_reliability(q.get(), DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  if (kind == Kind::kDurableState) {
    dds_qset_durability(q.get(), DDS_DURABILITY_TRANSIENT_LOCAL);
    dds_qset_history(q.get(), DDS_HISTORY_KEEP_LAST, 1);
    dds_qset_durability_service(q.get(), 0, DDS_HISTORY_KEEP_LAST, 1, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  } else {
    dds_qset_durability(q.get(), DDS_DURABILITY_VOLATILE);
    dds_qset_history(q.get(), DDS_HISTORY_KEEP_ALL, 0);
  }
  // Instances are disposed explicitly (a worker leaving, a job ending). Without auto-dispose, a
  // writer lost with its participant's lease shows up as NOT_ALIVE_NO_WRITERS, so readers can
  // tell a crash from a clean exit.
  dds_qset_writer_data_lifecycle(q.get(), false);
  return q;
}

// ---- Conversion helpers --------------------------------------------------------------------

char* CStr(const std::string& s) { return const_cast<char*>(s.c_str()); }
std::string Str(const char* s) { return s ? std::string(s) : std::string(); }

template <class M>
struct Traits;

// A protobuf record in its keyed envelope: the key is the record's job (or worker) id, the rest
// its bytes.
// Thrown by a record's conversion when its bytes do not parse: the sample is then invalid, but
// still names its instance (the envelope's key).
template <class P>
struct MalformedRecord {
  P key_only;
};

template <class Seq>
void PutBytes(Seq& seq, const std::string& bytes) {
  seq._maximum = seq._length = static_cast<uint32_t>(bytes.size());
  seq._buffer = reinterpret_cast<uint8_t*>(const_cast<char*>(bytes.data()));
  seq._release = false;
}

// The key alone (an invalid sample, a dispose) comes with no bytes; bytes that do not parse make
// the sample invalid (Take).
template <class P, class Seq>
bool ParseRecord(const Seq& seq, P& p) {
  return seq._buffer == nullptr || seq._length == 0 || p.ParseFromArray(seq._buffer, static_cast<int>(seq._length));
}

#define TUNER_RECORD_TRAITS(P, CType, Name, key, kind)                                  \
  template <>                                                                          \
  struct Traits<P> {                                                                   \
    using C = CType;                                                                   \
    static constexpr const char* kName = Name;                                         \
    static constexpr Kind kKind = Kind::kind;                                          \
    static const dds_topic_descriptor_t* Desc() { return &CType##_desc; }              \
    struct Scratch {                                                                   \
      std::string bytes;                                                               \
    };                                                                                 \
    static void ToC(const P& m, C& c, Scratch& s) {                                    \
      c.key = CStr(m.key());                                                           \
      s.bytes = m.SerializeAsString();                                                 \
      PutBytes(c.record, s.bytes);                                                     \
    }                                                                                  \
    static P FromC(const C& c) {                                                       \
      P p;                                                                             \
      const bool parsed = ParseRecord(c.record, p);                                    \
      if (!parsed) p.Clear();                                                          \
      p.set_##key(Str(c.key)); /* the envelope's key wins over the bytes' */          \
      if (!parsed) throw MalformedRecord<P>{std::move(p)};                             \
      return p;                                                                        \
    }                                                                                  \
  };
// Every record topic: its protobuf type, the idlc envelope, the topic's name, the key, the QoS kind.
#define TUNER_RECORDS(X)                                                                            \
  X(tuner::v1::JobSubmit, tuner_JobSubmit, "tuner_job_submit", job_id, kDurableState)               \
  X(tuner::v1::JobControl, tuner_JobControl, "tuner_job_control", job_id, kDurableState)            \
  X(tuner::v1::ResultRequest, tuner_ResultRequest, "tuner_result_request", job_id, kStream)         \
  X(tuner::v1::JobStatus, tuner_JobStatus, "tuner_job_status", job_id, kDurableState)               \
  X(tuner::v1::JobSpecRecord, tuner_JobSpec, "tuner_job_spec", job_id, kDurableState)               \
  X(tuner::v1::Progress, tuner_Progress, "tuner_progress", job_id, kDurableState)                   \
  X(tuner::v1::JobRecord, tuner_JobResult, "tuner_job_result", job_id, kDurableState)               \
  X(tuner::v1::WorkerInfo, tuner_WorkerInfo, "tuner_worker_info", worker_id, kDurableState)         \
  X(tuner::v1::WorkerStatus, tuner_WorkerStatus, "tuner_worker_status", worker_id, kDurableState)   \
  X(tuner::v1::CoordinatorInfo, tuner_CoordinatorInfo, "tuner_coordinator", coordinator_id, kDurableState) \
  X(tuner::v1::EvalRequest, tuner_EvalRequest, "tuner_eval_request", worker_id, kStream)                 \
  X(tuner::v1::EvalResult, tuner_EvalResult, "tuner_eval_result", worker_id, kStream)
TUNER_RECORDS(TUNER_RECORD_TRAITS)
#undef TUNER_RECORD_TRAITS

template <class M>
int32_t CreateTopic(Domain& d) {
  QosPtr q = MakeQos(Traits<M>::kKind);
  return d.TopicFor(Traits<M>::kName, Traits<M>::Desc(), q.get());
}

int32_t CreateScope(int32_t participant, bool publisher, const std::string& partition) {
  QosPtr q(dds_create_qos());
  if (!partition.empty()) dds_qset_partition1(q.get(), partition.c_str());
  return publisher ? Check(dds_create_publisher(participant, q.get(), nullptr), "dds_create_publisher")
                   : Check(dds_create_subscriber(participant, q.get(), nullptr), "dds_create_subscriber");
}

InstanceState ToState(dds_instance_state_t s) {
  switch (s) {
    case DDS_IST_NOT_ALIVE_DISPOSED:
      return InstanceState::kDisposed;
    case DDS_IST_NOT_ALIVE_NO_WRITERS:
      return InstanceState::kNoWriters;
    default:
      return InstanceState::kAlive;
  }
}

// Takes every available sample of `reader`, in loans of 64, calling visit(sample, info) on each.
template <class Visit>
void TakeAll(dds_entity_t reader, Visit&& visit) {
  constexpr int kMax = 64;
  for (;;) {
    void* samples[kMax] = {nullptr};
    dds_sample_info_t infos[kMax];
    const int n = Check(dds_take(reader, samples, infos, kMax, kMax), "dds_take");
    for (int i = 0; i < n; ++i) visit(samples[i], infos[i]);
    if (n > 0) Check(dds_return_loan(reader, samples, n), "dds_return_loan");
    if (n < kMax) return;
  }
}

bool PollUntil(Millis timeout, const std::function<bool()>& done) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    if (done()) return true;
    if (std::chrono::steady_clock::now() >= end) return false;
    std::this_thread::sleep_for(Millis(5));
  }
}

}  // namespace

Error::Error(const std::string& what, int32_t code) : std::runtime_error(what), code_(code) {}

void ConfigureFromProfile(const std::string& profile, bool override_existing) {
  if (!override_existing && std::getenv("CYCLONEDDS_URI") != nullptr) return;
  ::setenv("CYCLONEDDS_URI", profile.c_str(), 1);
}

void AddDiscoveryTag(const std::string& tag) {
  common::RequirePlainName("discovery tag", tag);
  const std::string element = "<Discovery><Tag>" + tag + "</Tag></Discovery>";
  const char* now = std::getenv("CYCLONEDDS_URI");
  std::string uri = now != nullptr ? now : "";
  if (uri.find(element) != std::string::npos) return;  // inherited from the parent process
  // Later parts of a comma-separated configuration override earlier ones.
  uri = uri.empty() ? element : uri + "," + element;
  ::setenv("CYCLONEDDS_URI", uri.c_str(), 1);
}

Domain::Domain(uint32_t domain_id) {
  participant_ = Check(dds_create_participant(domain_id, nullptr, nullptr), "dds_create_participant");
}

Domain::~Domain() { DeleteEntity(participant_, "participant"); }

namespace {
// Counts the samples of a built-in discovery topic whose participant is not `self`.
template <class Sample>
int CountRemote(dds_entity_t participant, dds_entity_t topic, const dds_guid_t Sample::*guid) {
  dds_guid_t self;
  Check(dds_get_guid(participant, &self), "dds_get_guid");
  const dds_entity_t reader = Check(dds_create_reader(participant, topic, nullptr, nullptr), "dds_create_reader(builtin)");
  int remote = 0;
  TakeAll(reader, [&](const void* sample, const dds_sample_info_t& info) {
    const auto* s = static_cast<const Sample*>(sample);
    if (info.valid_data && std::memcmp(&(s->*guid), &self, sizeof self) != 0) ++remote;
  });
  DeleteEntity(reader, "builtin reader");
  return remote;
}
}  // namespace

int Domain::RemoteParticipants() {
  return CountRemote(participant_, DDS_BUILTIN_TOPIC_DCPSPARTICIPANT, &dds_builtintopic_participant_t::key);
}

int Domain::RemoteWriters() {
  return CountRemote(participant_, DDS_BUILTIN_TOPIC_DCPSPUBLICATION, &dds_builtintopic_endpoint_t::participant_key);
}

int32_t Domain::TopicFor(const char* name, const void* descriptor, const void* qos) {
  auto it = topics_.find(name);
  if (it != topics_.end()) return it->second;
  const int32_t t = Check(dds_create_topic(participant_, static_cast<const dds_topic_descriptor_t*>(descriptor),
                                           name, static_cast<const dds_qos_t*>(qos), nullptr),
                          "dds_create_topic");
  topics_[name] = t;
  return t;
}

template <class M>
Writer<M>::Writer(Domain& domain, const std::string& partition) {
  const int32_t topic = CreateTopic<M>(domain);
  publisher_ = CreateScope(domain.participant(), true, partition);
  QosPtr q = MakeQos(Traits<M>::kKind);
  writer_ = Check(dds_create_writer(publisher_, topic, q.get(), nullptr), "dds_create_writer");
}

template <class M>
Writer<M>::~Writer() {
  DeleteEntity(publisher_, "publisher");
}

namespace {
// The C sample of `m` (borrowing its strings and buffers) for the duration of `call`.
template <class M, class Call>
void WithSample(const M& m, Call&& call) {
  typename Traits<M>::C c{};
  typename Traits<M>::Scratch s;
  Traits<M>::ToC(m, c, s);
  call(&c);
}
}  // namespace

template <class M>
void Writer<M>::Write(const M& m) {
  WithSample(m, [&](const void* c) { Check(dds_write(writer_, c), "dds_write"); });
}

template <class M>
void Writer<M>::WriteOnce(const M& m) {
  WithSample(m, [&](const void* c) {
    Check(dds_write(writer_, c), "dds_write");
    Check(dds_unregister_instance(writer_, c), "dds_unregister_instance");
  });
}

template <class M>
void Writer<M>::Dispose(const M& key) {
  WithSample(key, [&](const void* c) { Check(dds_dispose(writer_, c), "dds_dispose"); });
}

template <class M>
void Writer<M>::Unregister(const M& key) {
  WithSample(key, [&](const void* c) { Check(dds_unregister_instance(writer_, c), "dds_unregister_instance"); });
}

template <class M>
int Writer<M>::MatchedReaders() const {
  dds_publication_matched_status_t st;
  Check(dds_get_publication_matched_status(writer_, &st), "dds_get_publication_matched_status");
  return static_cast<int>(st.current_count);
}

template <class M>
bool Writer<M>::WaitForReaders(int n, Millis timeout) const {
  return PollUntil(timeout, [&] { return MatchedReaders() >= n; });
}

template <class M>
bool Writer<M>::WaitForAcks(Millis timeout) const {
  return dds_wait_for_acks(writer_, ToDds(timeout)) == DDS_RETCODE_OK;
}

template <class M>
Reader<M>::Reader(Domain& domain, const std::string& partition) {
  const int32_t topic = CreateTopic<M>(domain);
  subscriber_ = CreateScope(domain.participant(), false, partition);
  QosPtr q = MakeQos(Traits<M>::kKind);
  reader_ = Check(dds_create_reader(subscriber_, topic, q.get(), nullptr), "dds_create_reader");
  condition_ = Check(dds_create_readcondition(reader_, DDS_ANY_STATE), "dds_create_readcondition");
}

template <class M>
Reader<M>::~Reader() {
  DeleteEntity(subscriber_, "subscriber");
}

template <class M>
std::vector<Received<M>> Reader<M>::Take() {
  std::vector<Received<M>> out;
  TakeAll(reader_, [&](const void* sample, const dds_sample_info_t& info) {
    Received<M> r;
    // Key fields are filled in invalid samples too, so the instance can be identified.
    r.valid = info.valid_data;
    try {
      r.data = Traits<M>::FromC(*static_cast<const typename Traits<M>::C*>(sample));
    } catch (MalformedRecord<M>& m) {
      std::fprintf(stderr, "transport: a %s sample whose record does not parse is taken as invalid\n",
                   Traits<M>::kName);
      r.data = std::move(m.key_only);
      r.valid = false;
      r.malformed = true;
    }
    r.state = ToState(info.instance_state);
    r.writer = IdentityOf(info.publication_handle);
    r.source_time_ns = info.source_timestamp;
    out.push_back(std::move(r));
  });
  return out;
}

template <class M>
const WriterIdentity& Reader<M>::IdentityOf(uint64_t publication_handle) {
  static const WriterIdentity kUnknown;
  if (publication_handle == 0) return kUnknown;
  auto it = writers_.find(publication_handle);
  if (it != writers_.end()) return it->second;
  dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader_, publication_handle);
  if (ep == nullptr) return kUnknown;  // already unmatched: nothing to attribute the sample to
  WriterIdentity id;
  id.known = true;
  uint32_t n = 0;
  char** names = nullptr;
  if (ep->qos != nullptr && dds_qget_partition(ep->qos, &n, &names) && n > 0) id.partition = names[0];
  for (uint32_t k = 0; k < n; ++k) dds_free(names[k]);
  dds_free(names);
  id.participant = ParticipantHex(ep->participant_key);
  dds_builtintopic_free_endpoint(ep);
  return writers_.emplace(publication_handle, std::move(id)).first->second;
}

template <class M>
bool Reader<M>::HasWriterOf(const std::string& participant) const {
  dds_instance_handle_t handles[256];
  const dds_return_t n = dds_get_matched_publications(reader_, handles, 256);
  for (dds_return_t k = 0; k < n; ++k) {
    dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader_, handles[k]);
    if (ep == nullptr) continue;
    const bool of = ParticipantHex(ep->participant_key) == participant;
    dds_builtintopic_free_endpoint(ep);
    if (of) return true;
  }
  return false;
}

template <class M>
int Reader<M>::MatchedWriters() const {
  dds_subscription_matched_status_t st;
  Check(dds_get_subscription_matched_status(reader_, &st), "dds_get_subscription_matched_status");
  return static_cast<int>(st.current_count);
}

template <class M>
bool Reader<M>::WaitForWriters(int n, Millis timeout) const {
  return PollUntil(timeout, [&] { return MatchedWriters() >= n; });
}

template <class M>
bool Reader<M>::WaitForHistory(Millis timeout) const {
  return dds_reader_wait_for_historical_data(reader_, ToDds(timeout)) == DDS_RETCODE_OK;
}

Guard::Guard(Domain& domain) {
  guard_ = Check(dds_create_guardcondition(domain.participant()), "dds_create_guardcondition");
}
Guard::~Guard() { DeleteEntity(guard_, "guard condition"); }
void Guard::Trigger() { Check(dds_set_guardcondition(guard_, true), "dds_set_guardcondition"); }
void Guard::Reset() { Check(dds_set_guardcondition(guard_, false), "dds_set_guardcondition"); }

WaitSet::WaitSet(Domain& domain) {
  waitset_ = Check(dds_create_waitset(domain.participant()), "dds_create_waitset");
}
WaitSet::~WaitSet() { DeleteEntity(waitset_, "waitset"); }
void WaitSet::Attach(int32_t condition) {
  Check(dds_waitset_attach(waitset_, condition, condition), "dds_waitset_attach");
}
int WaitSet::Wait(Millis timeout) {
  dds_attach_t triggered[16];
  return Check(dds_waitset_wait(waitset_, triggered, 16, ToDds(timeout)), "dds_waitset_wait");
}

#define TUNER_INSTANTIATE(M) \
  template class Writer<M>;  \
  template class Reader<M>;
#define TUNER_INSTANTIATE_RECORD(P, ...) TUNER_INSTANTIATE(P)
TUNER_RECORDS(TUNER_INSTANTIATE_RECORD)
#undef TUNER_INSTANTIATE_RECORD
#undef TUNER_INSTANTIATE
#undef TUNER_RECORDS

}  // namespace transport
