#include "store/job_store.h"

#include <sys/stat.h>

#include <sqlite3.h>

#include <stdexcept>
#include <string>

namespace store {
namespace {

class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) {
      throw std::runtime_error(std::string("job store: cannot prepare '") + sql + "': " + sqlite3_errmsg(db));
    }
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement& Text(int i, const std::string& s) {
    sqlite3_bind_text(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& Blob(int i, const std::string& s) {
    sqlite3_bind_blob(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& Int(int i, int v) {
    sqlite3_bind_int(stmt_, i, v);
    return *this;
  }
  Statement& Real(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  int Step() {
    const int rc = sqlite3_step(stmt_);
    if (rc != SQLITE_ROW && rc != SQLITE_DONE) {
      throw std::runtime_error(std::string("job store: ") + sqlite3_errmsg(db_));
    }
    return rc;
  }
  std::string Column(int i) const {
    const void* p = sqlite3_column_blob(stmt_, i);
    const int n = sqlite3_column_bytes(stmt_, i);
    return p ? std::string(static_cast<const char*>(p), static_cast<size_t>(n)) : std::string();
  }
  int ColumnInt(int i) const { return sqlite3_column_int(stmt_, i); }
  double ColumnReal(int i) const { return sqlite3_column_double(stmt_, i); }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

}  // namespace

JobStore::JobStore(const std::string& path) {
  if (sqlite3_open(path.c_str(), &db_) != SQLITE_OK) {
    const std::string msg = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw std::runtime_error("job store: cannot open '" + path + "': " + msg);
  }
  // The store holds every job's text and result: only its owner reads it, even when the file
  // (or its journals) existed before with a wider mode; new ones are made so by the umask.
  if (path != ":memory:") {
    for (const char* suffix : {"", "-wal", "-shm"}) ::chmod((path + suffix).c_str(), S_IRUSR | S_IWUSR);
  }
  sqlite3_busy_timeout(db_, 5000);
  Exec("PRAGMA journal_mode=WAL");
  Exec("PRAGMA synchronous=NORMAL");
  Exec("CREATE TABLE IF NOT EXISTS jobs ("
       " job_id TEXT PRIMARY KEY, client_id TEXT, spec_text TEXT, state INTEGER, message TEXT,"
       " checkpoint BLOB, checkpoint_generation INTEGER DEFAULT 0, result BLOB, elapsed_s REAL DEFAULT 0,"
       " created TEXT DEFAULT CURRENT_TIMESTAMP, updated TEXT DEFAULT CURRENT_TIMESTAMP)");
  Exec("CREATE TABLE IF NOT EXISTS generations ("
       " job_id TEXT, generation INTEGER, record BLOB, PRIMARY KEY (job_id, generation))");
}

JobStore::~JobStore() { sqlite3_close(db_); }

void JobStore::Exec(const std::string& sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string msg = err ? err : "unknown error";
    sqlite3_free(err);
    throw std::runtime_error("job store: " + msg);
  }
}

bool JobStore::Insert(const std::string& job_id, const std::string& client_id, const std::string& spec_text,
                      tuner::v1::Job::State state, const std::string& message) {
  std::lock_guard<std::mutex> lock(mu_);
  Statement s(db_, "INSERT OR IGNORE INTO jobs (job_id, client_id, spec_text, state, message) VALUES (?,?,?,?,?)");
  s.Text(1, job_id).Text(2, client_id).Text(3, spec_text).Int(4, state).Text(5, message).Step();
  return sqlite3_changes(db_) == 1;
}

bool JobStore::Contains(const std::string& job_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  Statement s(db_, "SELECT 1 FROM jobs WHERE job_id=?");
  s.Text(1, job_id);
  return s.Step() == SQLITE_ROW;
}

void JobStore::SetState(const std::string& job_id, tuner::v1::Job::State state, const std::string& message) {
  std::lock_guard<std::mutex> lock(mu_);
  Statement s(db_, "UPDATE jobs SET state=?, message=?, updated=CURRENT_TIMESTAMP WHERE job_id=?");
  s.Int(1, state).Text(2, message).Text(3, job_id).Step();
}

void JobStore::Checkpoint(const std::string& job_id, int generation, const std::string& optimizer_state,
                          const std::vector<std::string>& records, double elapsed_s) {
  std::lock_guard<std::mutex> lock(mu_);
  Exec("BEGIN");
  try {
    const int first = generation - static_cast<int>(records.size()) + 1;
    for (size_t k = 0; k < records.size(); ++k) {
      Statement g(db_, "INSERT OR REPLACE INTO generations (job_id, generation, record) VALUES (?,?,?)");
      g.Text(1, job_id).Int(2, first + static_cast<int>(k)).Blob(3, records[k]).Step();
    }
    Statement s(db_, "UPDATE jobs SET checkpoint=?, checkpoint_generation=?, elapsed_s=?, updated=CURRENT_TIMESTAMP"
                     " WHERE job_id=?");
    s.Blob(1, optimizer_state).Int(2, generation).Real(3, elapsed_s).Text(4, job_id).Step();
  } catch (...) {
    Exec("ROLLBACK");
    throw;
  }
  Exec("COMMIT");
}

void JobStore::Finish(const std::string& job_id, tuner::v1::Job::State state, const std::string& message,
                      const std::string& result, double elapsed_s) {
  std::lock_guard<std::mutex> lock(mu_);
  Statement s(db_, "UPDATE jobs SET state=?, message=?, result=?, elapsed_s=?, updated=CURRENT_TIMESTAMP WHERE job_id=?");
  s.Int(1, state).Text(2, message).Blob(3, result).Real(4, elapsed_s).Text(5, job_id).Step();
}

namespace {
constexpr const char* kJobColumns =
    "SELECT job_id, client_id, spec_text, state, message, checkpoint, checkpoint_generation, result,"
    " elapsed_s, CAST(strftime('%s', created) AS INTEGER), CAST(strftime('%s', updated) AS INTEGER) FROM jobs";

StoredJob RowToJob(Statement& s) {
  StoredJob j;
  j.job_id = s.Column(0);
  j.client_id = s.Column(1);
  j.spec_text = s.Column(2);
  j.state = static_cast<tuner::v1::Job::State>(s.ColumnInt(3));
  j.message = s.Column(4);
  j.checkpoint = s.Column(5);
  j.checkpoint_generation = s.ColumnInt(6);
  j.result = s.Column(7);
  j.elapsed_s = s.ColumnReal(8);
  j.created_unix_ms = static_cast<int64_t>(s.ColumnReal(9)) * 1000;
  j.updated_unix_ms = static_cast<int64_t>(s.ColumnReal(10)) * 1000;
  return j;
}
}  // namespace

void JobStore::ForEach(const std::function<void(StoredJob&)>& fn) const {
  std::lock_guard<std::mutex> lock(mu_);
  Statement s(db_, (std::string(kJobColumns) + " ORDER BY rowid").c_str());
  while (s.Step() == SQLITE_ROW) {
    StoredJob j = RowToJob(s);
    fn(j);
  }
}

std::optional<StoredJob> JobStore::Load(const std::string& job_id) const {
  std::lock_guard<std::mutex> lock(mu_);
  Statement s(db_, (std::string(kJobColumns) + " WHERE job_id=?").c_str());
  s.Text(1, job_id);
  if (s.Step() != SQLITE_ROW) return std::nullopt;
  return RowToJob(s);
}

std::vector<std::string> JobStore::Generations(const std::string& job_id, int up_to) const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<std::string> out;
  Statement g(db_, "SELECT record FROM generations WHERE job_id=? AND generation<=? ORDER BY generation");
  g.Text(1, job_id).Int(2, up_to);
  while (g.Step() == SQLITE_ROW) out.push_back(g.Column(0));
  return out;
}

std::vector<StoredJob> JobStore::LoadAll() const {
  std::vector<StoredJob> out;
  ForEach([&](StoredJob& j) { out.push_back(std::move(j)); });
  for (StoredJob& j : out) j.generations = Generations(j.job_id, j.checkpoint_generation);
  return out;
}

WriteBehind::WriteBehind(JobStore& store, std::function<void(const std::string&)> on_error,
                         std::chrono::milliseconds retry_interval)
    : store_(store),
      on_error_(std::move(on_error)),
      retry_interval_(retry_interval),
      writes_(1, [this](std::function<void(JobStore&)>& w) { Write(w); }) {}

std::string WriteBehind::LastError() const {
  std::lock_guard<std::mutex> lock(mu_);
  return last_error_;
}

WriteBehind::~WriteBehind() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  stop_cv_.notify_all();
  writes_.Join();  // what is queued is still tried, once
}

void WriteBehind::Post(std::function<void(JobStore&)> write) { writes_.Post(std::move(write)); }

void WriteBehind::Flush() { writes_.WaitIdle(); }

bool WriteBehind::FlushFor(std::chrono::milliseconds timeout) { return writes_.WaitIdleFor(timeout); }

void WriteBehind::Write(std::function<void(JobStore&)>& write) {
  for (;;) {
    std::string error;
    try {
      write(store_);
    } catch (const std::exception& e) {
      error = e.what();
    }
    std::unique_lock<std::mutex> lock(mu_);
    if (error.empty()) {
      failing_ = false;
      return;
    }
    const bool first = !failing_.exchange(true) || last_error_ != error;
    last_error_ = error;
    if (first && on_error_) on_error_(error);
    if (stop_) return;  // shutting down: what cannot be written now is given up
    stop_cv_.wait_for(lock, retry_interval_, [&] { return stop_; });
  }
}

}  // namespace store
