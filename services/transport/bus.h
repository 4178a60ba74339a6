// RAII over the Cyclone DDS C API for the service's topics. This library is the only code that
// includes dds/dds.h; everything else sees the protobuf records of idl/service.proto and the
// plain messages of messages.h.
//
// Every DDS call's return code is checked; a failure throws transport::Error naming the call and
// dds_strretcode's text. Every wait takes a timeout.
#pragma once

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "transport/messages.h"

namespace transport {

class Error : public std::runtime_error {
 public:
  Error(const std::string& what, int32_t code);
  int32_t code() const { return code_; }

 private:
  int32_t code_;
};

using Millis = std::chrono::milliseconds;

// Owns a domain participant. The Cyclone configuration comes from CYCLONEDDS_URI (see
// deploy/cyclonedds-loopback.xml); ConfigureFromProfile sets it before the first participant.
class Domain {
 public:
  explicit Domain(uint32_t domain_id);
  ~Domain();
  Domain(const Domain&) = delete;
  Domain& operator=(const Domain&) = delete;
  int32_t participant() const { return participant_; }
  // The topic of a message type, created once per participant.
  int32_t TopicFor(const char* name, const void* descriptor, const void* qos);
  // What discovery has found so far of other participants, and of their writers (of any topic):
  // how an outsider without credentials is shown to learn nothing.
  int RemoteParticipants();
  int RemoteWriters();

 private:
  int32_t participant_ = 0;
  std::map<std::string, int32_t> topics_;
};

// Sets CYCLONEDDS_URI to `profile` (a file path or inline XML) unless the user already set it.
void ConfigureFromProfile(const std::string& profile, bool override_existing);
// Adds Discovery/Tag to CYCLONEDDS_URI: participants with different tags ignore each other even on
// the same domain, so every test and every local system can have a world of its own.
void AddDiscoveryTag(const std::string& tag);

enum class InstanceState { kAlive, kDisposed, kNoWriters };

// Who wrote a received sample, as discovery reports it: the writer's partition and the GUID of
// its participant. Under DDS Security the participant has been authenticated and its signed
// permissions decide in which partitions it may write, so a worker's partition names the worker.
struct WriterIdentity {
  bool known = false;        // false if the writer had gone before its first sample was taken
  std::string partition;     // the writer's first partition, "" for the default partition
  std::string participant;   // participant GUID as 32 hex digits
};

template <class M>
struct Received {
  M data;
  bool valid = true;
  // The sample carried a record whose bytes do not parse (valid is false, data holds its key): not
  // to be mistaken for the key-only samples of instance state changes.
  bool malformed = false;
  InstanceState state = InstanceState::kAlive;
  WriterIdentity writer;
  // When the writer wrote the sample (its clock, nanoseconds since the Unix epoch).
  int64_t source_time_ns = 0;
};

// A typed writer. `partition` empty means the default partition.
template <class M>
class Writer {
 public:
  Writer(Domain& domain, const std::string& partition = "");
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  void Write(const M& m);
  // Writes a sample that is an instance of its own (a request, a result) and lets go of the
  // instance at once: readers free it when they have taken the sample, instead of keeping one
  // instance per sample for as long as this writer lives.
  void WriteOnce(const M& m);
  void Dispose(const M& key);     // the instance ends (readers see kDisposed)
  void Unregister(const M& key);
  int MatchedReaders() const;
  bool WaitForReaders(int n, Millis timeout) const;
  // Waits until every matched reader has acknowledged what was written (before a process exits
  // with something its readers must still be told).
  bool WaitForAcks(Millis timeout) const;
  int32_t handle() const { return writer_; }

 private:
  int32_t publisher_ = 0, writer_ = 0;
};

// A typed reader. `partition` empty means the default partition; it may be a wildcard
// ("tuner.worker.*") to read from every matching partition, each sample then telling its writer.
template <class M>
class Reader {
 public:
  Reader(Domain& domain, const std::string& partition = "");
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;
  // Takes everything available (deep-copied out of the loan, which is returned).
  std::vector<Received<M>> Take();
  int MatchedWriters() const;
  bool WaitForWriters(int n, Millis timeout) const;
  // Whether a writer of the participant (its GUID as WriterIdentity gives it) has matched.
  bool HasWriterOf(const std::string& participant) const;
  // For durable topics: waits until the matched writers' history has arrived.
  bool WaitForHistory(Millis timeout) const;
  // A condition that is triggered while samples are available, for a WaitSet.
  int32_t condition() const { return condition_; }

 private:
  const WriterIdentity& IdentityOf(uint64_t publication_handle);

  int32_t subscriber_ = 0, reader_ = 0, condition_ = 0;
  // Discovery data of the writers seen so far, by publication handle (looked up once per writer,
  // and kept so that the samples a writer leaves behind when it is lost are still attributed).
  std::map<uint64_t, WriterIdentity> writers_;
};

// Wakes a WaitSet from another thread (e.g. a signal handler's flag watcher or shutdown).
class Guard {
 public:
  explicit Guard(Domain& domain);
  ~Guard();
  void Trigger();
  void Reset();
  int32_t handle() const { return guard_; }

 private:
  int32_t guard_ = 0;
};

class WaitSet {
 public:
  explicit WaitSet(Domain& domain);
  ~WaitSet();
  void Attach(int32_t condition);
  // Blocks until an attached condition triggers or the timeout passes; returns how many
  // conditions triggered (0 on timeout).
  int Wait(Millis timeout);

 private:
  int32_t waitset_ = 0;
};

}  // namespace transport
