// Scaling of the service with many workers: the real coordinator and N real worker processes
// (one thread each), evaluations of a fixed, known cost (the benchmark-only `bench_sleep_ms` job
// kind: each candidate sleeps, then scores by a sphere function), several population sizes.
//
// For each N it reports the time per generation on the coordinator's clock (the result's history:
// elapsed at each generation's end; generations after the first, so start-up and the first
// dispatch are excluded), the parallel efficiency T_ideal / T_measured with
// T_ideal = ceil(population / N) x cost, the workers that received work, and the bytes on the wire
// per evaluation: every interface's transmit counter in every network namespace of the run, read
// before and after the job, less the background rate measured over an idle interval with the same
// processes up (discovery and liveliness traffic, which does not depend on evaluations).
//
// Normally run by tests/bench/scaling_bench.sh, which makes the hosts (network namespaces on a
// bridge) and runs this program in the one that holds the coordinator; remote workers are started
// with `ip netns exec`. With --loopback everything runs in the current namespace on the built-in
// loopback profile and no bytes are counted (the ctest entry: results must agree across N).
//
// Usage: scaling_bench --bin DIR [--profile FILE --hub NS --remote NS,NS,...] [--loopback]
//          [--workers 1,2,4] [--populations 256] [--generations 6] [--sleep-ms 10]
//          [--even-split] [--batch-sizes K,...] [--domain D] [--idle-s 4] [--csv FILE] [--label TEXT]
//          [--logs DIR]
// Each population runs with the coordinator's own request sizing, then with --even-split's
// batch_size = ceil(population / N), then with each of --batch-sizes (0: the coordinator's own sizing
// again, to see what running first costs it). --csv appends the rows to
// FILE (with a header when it is new), each starting with --label.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/strings.h"
#include "../integration/harness.h"
#include "service/client.h"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

struct Options {
  std::string bin, profile, hub, logs, csv;
  std::string label = "loopback";  // first column of the CSV: which set-up measured the row
  std::vector<std::string> remote;
  bool loopback = false, even_split = false;
  std::vector<int> batch_sizes;  // further request sizings to run (the job's batch_size)
  std::vector<int> workers = {1, 2, 4, 8, 16, 32, 64};
  std::vector<int> populations = {256};
  int generations = 6;
  double sleep_ms = 10;
  double idle_s = 4;
  int domain = -1;
};

std::vector<int> IntList(const std::string& s, int min = 1) {
  std::vector<int> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const int v = std::stoi(item);
    if (v < min) throw std::invalid_argument("list value " + item + " must be >= " + std::to_string(min));
    out.push_back(v);
  }
  return out;
}

std::string IpPath() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"}) {
    if (access(p, X_OK) == 0) return p;
  }
  throw std::runtime_error("no ip(8) found");
}

// Transmit bytes per interface of one namespace (/proc/net/dev seen from inside it). Every packet
// is counted once, by its sender: on lo for traffic within a host, on eth0 for traffic between
// hosts (the bridge's ports are not read, so nothing is counted twice).
struct NsCounters {
  uint64_t lo_tx = 0, eth_tx = 0, eth_rx = 0;
};
using Counters = std::map<std::string, NsCounters>;

NsCounters ReadNamespace(const std::string& ip, const std::string& ns) {
  const std::string cmd = ip + " netns exec " + ns + " cat /proc/net/dev";
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) throw std::runtime_error("cannot run " + cmd);
  NsCounters c;
  char line[512];
  while (std::fgets(line, sizeof line, f)) {
    char* colon = std::strchr(line, ':');
    if (!colon) continue;
    *colon = '\0';
    std::string name(line);
    name.erase(0, name.find_first_not_of(' '));
    unsigned long long v[16] = {0};
    if (std::sscanf(colon + 1, "%llu %llu %llu %llu %llu %llu %llu %llu %llu %llu %llu %llu %llu %llu %llu %llu",
                    &v[0], &v[1], &v[2], &v[3], &v[4], &v[5], &v[6], &v[7], &v[8], &v[9], &v[10], &v[11], &v[12],
                    &v[13], &v[14], &v[15]) < 9) {
      continue;
    }
    if (name == "lo") c.lo_tx = v[8];
    if (name == "eth0") {
      c.eth_rx = v[0];
      c.eth_tx = v[8];
    }
  }
  if (pclose(f) != 0) throw std::runtime_error("reading counters failed: " + cmd);
  return c;
}

struct Traffic {
  double total = 0;  // every byte sent, all namespaces
  double link = 0;   // bytes through the coordinator host's eth0, both directions
};

Traffic Delta(const Counters& a, const Counters& b, const std::string& hub) {
  Traffic t;
  for (const auto& [ns, after] : b) {
    const NsCounters& before = a.at(ns);
    t.total += static_cast<double>((after.lo_tx - before.lo_tx) + (after.eth_tx - before.eth_tx));
    if (ns == hub) t.link += static_cast<double>((after.eth_tx - before.eth_tx) + (after.eth_rx - before.eth_rx));
  }
  return t;
}

class Net {
 public:
  explicit Net(const Options& o) : o_(o) {
    if (!o.loopback) {
      ip_ = IpPath();
      namespaces_ = o.remote;
      namespaces_.push_back(o.hub);
    }
  }
  bool counting() const { return !o_.loopback; }
  Counters Read() const {
    Counters c;
    for (const auto& ns : namespaces_) c[ns] = ReadNamespace(ip_, ns);
    return c;
  }
  // argv that starts `args` on remote host k (or here, for k < 0).
  std::vector<std::string> On(int k, std::vector<std::string> args) const {
    if (k < 0) return args;
    std::vector<std::string> out = {ip_, "netns", "exec", o_.remote[static_cast<size_t>(k)]};
    out.insert(out.end(), args.begin(), args.end());
    return out;
  }

 private:
  const Options& o_;
  std::string ip_;
  std::vector<std::string> namespaces_;
};

std::string JobText(const Options& o, int population, int batch_size) {
  std::ostringstream os;
  os << "name: \"scaling-p" << population << "\"\n"
     << "scenario { t_final_s: 0.01 }\n"
     << "bench_sleep_ms: " << o.sleep_ms << "\n"
     << "optimizer { algorithm: \"dgwoa\" population: " << population << " generations: " << o.generations
     << " seed: 1 }\n";
  if (batch_size > 0) os << "batch_size: " << batch_size << "\n";
  return os.str();
}

struct Row {
  std::string label;
  int workers = 0, local = 0, remote = 0, population = 0, batch_size = 0, generations = 0;
  double sleep_ms = 0, gen_ms_mean = 0, gen_ms_median = 0, gen_ms_max = 0, ideal_ms = 0, efficiency = 0;
  int active_workers = 0;
  uint64_t evaluations = 0, remote_evaluations = 0;
  double bytes_total = 0, bytes_background = 0, bytes_per_eval = 0, link_bytes_per_remote_eval = 0;
  double idle_bytes_per_s = 0, discovery_bytes = 0;
  double best_f = 0;
  // Means over the timed generations of their timelines (GenerationRecord), from each one's first
  // request: its last request, its first and its last answer taken.
  double sending_ms = 0, first_answer_ms = 0, last_answer_ms = 0;
  std::string history;  // every generation's best and mean, to compare runs bit for bit
};

std::string Hex(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%a", v);
  return buf;
}

void PrintCsvHeader(std::ostream& out) {
  out << "setup,workers,local_workers,remote_workers,population,batch_size,generations,sleep_ms,gen_ms_mean,"
         "gen_ms_median,gen_ms_max,ideal_gen_ms,efficiency,active_workers,evaluations,remote_evaluations,"
         "bytes_job,bytes_background,bytes_per_eval,link_bytes_per_remote_eval,idle_bytes_per_s,"
         "discovery_bytes,best_f,sending_ms,first_answer_ms,last_answer_ms\n";
}

void PrintCsvRow(std::ostream& out, const Row& r) {
  char buf[1024];
  std::snprintf(buf, sizeof buf,
                "%s,%d,%d,%d,%d,%s,%d,%g,%.2f,%.2f,%.2f,%.1f,%.4f,%d,%llu,%llu,%.0f,%.0f,%.1f,%.1f,%.0f,%.0f,%.17g,%.3f,%.3f,"
                "%.3f\n",
                r.label.c_str(), r.workers, r.local, r.remote, r.population,
                r.batch_size > 0 ? std::to_string(r.batch_size).c_str() : "auto", r.generations, r.sleep_ms,
                r.gen_ms_mean, r.gen_ms_median, r.gen_ms_max, r.ideal_ms, r.efficiency, r.active_workers,
                static_cast<unsigned long long>(r.evaluations), static_cast<unsigned long long>(r.remote_evaluations),
                r.bytes_total, r.bytes_background, r.bytes_per_eval, r.link_bytes_per_remote_eval,
                r.idle_bytes_per_s, r.discovery_bytes, r.best_f, r.sending_ms, r.first_answer_ms, r.last_answer_ms);
  out << buf;
}

// One N: the coordinator, N workers (half of them, rounded down, spread over the remote hosts),
// an idle interval, then one job per population (and per request sizing).
std::vector<Row> RunWorkers(const Options& o, const Net& net, int n, const std::string& logdir) {
  std::filesystem::create_directories(logdir);
  const std::string store = logdir + "/jobs.sqlite";
  std::filesystem::remove(store);
  const std::string domain = std::to_string(o.domain);
  auto dds = [&](std::vector<std::string> args) {
    args.insert(args.end(), {"--domain", domain});
    if (!o.profile.empty()) args.insert(args.end(), {"--profile", o.profile});
    return args;
  };
  const Counters before_start = net.counting() ? net.Read() : Counters{};
  const auto t_start = Clock::now();
  harness::Proc coordinator(dds({o.bin + "/coordinator", "--store", store}), logdir + "/coordinator.log");
  const int remote = o.loopback || o.remote.empty() ? 0 : n / 2;
  std::vector<std::unique_ptr<harness::Proc>> workers;
  std::set<std::string> remote_ids;
  for (int i = 0; i < n; ++i) {
    const std::string id = "w" + std::to_string(i);
    // Workers n - remote .. n - 1 are remote, round-robin over the hosts.
    const int host = i >= n - remote ? (i - (n - remote)) % static_cast<int>(o.remote.size()) : -1;
    if (host >= 0) remote_ids.insert(id);
    workers.push_back(std::make_unique<harness::Proc>(
        net.On(host, dds({o.bin + "/worker", "--id", id, "--threads", "1"})), logdir + "/worker-" + id + ".log"));
  }
  service::Client client(static_cast<uint32_t>(o.domain), "scaling-bench");
  if (!client.Connect(60s)) throw std::runtime_error("no coordinator answered (logs in " + logdir + ")");
  if (!client.WaitUntil([&] { return client.Workers().size() == static_cast<size_t>(n); }, 120s)) {
    throw std::runtime_error("only " + std::to_string(client.Workers().size()) + " of " + std::to_string(n) +
                             " workers joined (logs in " + logdir + ")");
  }
  // Discovery settles (every participant learns every other's endpoints) before the idle interval.
  client.WaitUntil([] { return false; }, std::chrono::milliseconds(3000));
  const double startup_s = std::chrono::duration<double>(Clock::now() - t_start).count();
  Counters idle_a, idle_b;
  double idle_rate = 0, discovery = 0;
  if (net.counting()) {
    idle_a = net.Read();
    const auto t0 = Clock::now();
    client.WaitUntil([] { return false; }, std::chrono::milliseconds(static_cast<int>(o.idle_s * 1000)));
    idle_b = net.Read();
    const double dt = std::chrono::duration<double>(Clock::now() - t0).count();
    idle_rate = Delta(idle_a, idle_b, o.hub).total / dt;
    // Start-up traffic above the idle rate: the one-off cost of discovery.
    discovery = Delta(before_start, idle_a, o.hub).total - idle_rate * startup_s;
  }
  std::vector<Row> rows;
  for (int population : o.populations) {
    std::vector<int> sizings = {0};
    // Requests of an even share of the generation: ceil(population / N) candidates each.
    if (o.even_split) sizings.push_back((population + n - 1) / n);
    sizings.insert(sizings.end(), o.batch_sizes.begin(), o.batch_sizes.end());
    for (int batch_size : sizings) {
      const auto evaluated_before = client.Workers();
      const Counters a = net.counting() ? net.Read() : Counters{};
      const auto t0 = Clock::now();
      const std::string id = client.Submit(JobText(o, population, batch_size));
      const auto end = client.WaitForEnd(id, 1800s);
      const double wall_s = std::chrono::duration<double>(Clock::now() - t0).count();
      const Counters b = net.counting() ? net.Read() : Counters{};
      std::optional<tuner::v1::JobRecord> r;
      client.WaitUntil([&] { return (r = client.Result(id)).has_value(); }, 30s);
      if (!end || !r || end->state() != tuner::v1::Job::DONE) {
        throw std::runtime_error("job " + id + " (N = " + std::to_string(n) + ", population " +
                                 std::to_string(population) + ") did not finish (logs in " + logdir + ")");
      }
      // The worker list is published twice a second: wait for the counts to reach the total.
      std::map<std::string, tuner::v1::WorkerStatus> after;
      client.WaitUntil(
          [&] {
            after = client.Workers();
            uint64_t sum = 0;
            for (const auto& [wid, w] : after) {
              auto it = evaluated_before.find(wid);
              sum += w.evaluated() - (it == evaluated_before.end() ? 0 : it->second.evaluated());
            }
            return sum >= r->evaluations();
          },
          5s);
      Row row;
      row.label = o.label;
      row.workers = n;
      row.remote = remote;
      row.local = n - remote;
      row.population = population;
      row.batch_size = batch_size;
      const auto& history = r->history().record();
      row.generations = history.size();
      row.sleep_ms = o.sleep_ms;
      std::vector<double> per_gen;
      for (int g = 1; g < history.size(); ++g) {
        per_gen.push_back(1e3 * (history[g].elapsed_s() - history[g - 1].elapsed_s()));
        row.sending_ms += 1e3 * history[g].sending_s() / (history.size() - 1);
        row.first_answer_ms += 1e3 * history[g].first_answer_s() / (history.size() - 1);
        row.last_answer_ms += 1e3 * history[g].last_answer_s() / (history.size() - 1);
      }
      if (per_gen.empty()) throw std::runtime_error("a run needs at least 2 generations to time one");
      row.gen_ms_mean = 1e3 * (history.rbegin()->elapsed_s() - history.begin()->elapsed_s()) /
                        static_cast<double>(per_gen.size());
      std::vector<double> sorted = per_gen;
      std::sort(sorted.begin(), sorted.end());
      row.gen_ms_median = sorted[sorted.size() / 2];
      row.gen_ms_max = sorted.back();
      row.ideal_ms = std::ceil(static_cast<double>(population) / n) * o.sleep_ms;
      row.efficiency = row.ideal_ms / row.gen_ms_mean;
      row.evaluations = r->evaluations();
      for (const auto& [wid, w] : after) {
        auto it = evaluated_before.find(wid);
        const uint64_t d = w.evaluated() - (it == evaluated_before.end() ? 0 : it->second.evaluated());
        if (d > 0) ++row.active_workers;
        if (remote_ids.count(wid)) row.remote_evaluations += d;
      }
      row.best_f = r->best_f();
      for (const auto& h : history) row.history += Hex(h.best_f()) + "/" + Hex(h.mean_f()) + " ";
      if (net.counting()) {
        const Traffic t = Delta(a, b, o.hub);
        const double idle_link = Delta(idle_a, idle_b, o.hub).link / o.idle_s;
        row.bytes_total = t.total;
        row.bytes_background = idle_rate * wall_s;
        row.bytes_per_eval = (t.total - row.bytes_background) / static_cast<double>(r->evaluations());
        row.link_bytes_per_remote_eval =
            row.remote_evaluations > 0
                ? (t.link - idle_link * wall_s) / static_cast<double>(row.remote_evaluations)
                : 0;
        row.idle_bytes_per_s = idle_rate;
        row.discovery_bytes = discovery;
      }
      rows.push_back(row);
    }
  }
  coordinator.Signal(SIGTERM);
  for (auto& w : workers) w->Signal(SIGTERM);
  for (auto& w : workers) w->Wait(10s);
  coordinator.Wait(10s);
  return rows;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      if (a == "--bin") {
        o.bin = next();
      } else if (a == "--profile") {
        o.profile = next();
      } else if (a == "--hub") {
        o.hub = next();
      } else if (a == "--remote") {
        o.remote = common::SplitList(next());
      } else if (a == "--loopback") {
        o.loopback = true;
      } else if (a == "--even-split") {
        o.even_split = true;
      } else if (a == "--batch-sizes") {
        o.batch_sizes = IntList(next(), 0);  // 0: the coordinator's own sizing again
      } else if (a == "--workers") {
        o.workers = IntList(next());
      } else if (a == "--populations") {
        o.populations = IntList(next());
      } else if (a == "--generations") {
        o.generations = std::stoi(next());
      } else if (a == "--sleep-ms") {
        o.sleep_ms = std::stod(next());
      } else if (a == "--idle-s") {
        o.idle_s = std::stod(next());
      } else if (a == "--domain") {
        o.domain = std::stoi(next());
      } else if (a == "--label") {
        o.label = next();
      } else if (a == "--csv") {
        o.csv = next();
      } else if (a == "--logs") {
        o.logs = next();
      } else {
        throw std::invalid_argument("unknown option " + a);
      }
    }
    if (o.bin.empty()) throw std::invalid_argument("--bin DIR is required");
    if (!o.loopback && (o.profile.empty() || o.hub.empty() || o.remote.empty())) {
      throw std::invalid_argument("give --profile, --hub and --remote (see scaling_bench.sh), or --loopback");
    }
    if (o.generations < 2) throw std::invalid_argument("--generations must be >= 2");
    if (o.domain < 0) o.domain = 10 + static_cast<int>(getpid() % 200);
    // A discovery tag of this run's own keeps it apart from anything else on the domain.
    if (!std::getenv("TUNER_DISCOVERY_TAG")) {
      ::setenv("TUNER_DISCOVERY_TAG", ("scaling-bench-" + std::to_string(getpid())).c_str(), 1);
    }
    ::unsetenv("CYCLONEDDS_URI");
    cli::ApplyDdsOptions(cli::DdsOptions{static_cast<uint32_t>(o.domain), o.profile});
    if (o.logs.empty()) o.logs = (std::filesystem::temp_directory_path() / ("scaling-bench-" + std::to_string(getpid()))).string();
    const Net net(o);

    std::vector<Row> rows;
    PrintCsvHeader(std::cout);
    for (int n : o.workers) {
      for (const Row& r : RunWorkers(o, net, n, o.logs + "/n" + std::to_string(n))) {
        PrintCsvRow(std::cout, r);
        std::cout.flush();
        rows.push_back(r);
      }
    }
    if (!o.csv.empty()) {
      // Rows are appended to an existing file, so that several set-ups make one table.
      const bool fresh = !std::filesystem::exists(o.csv) || std::filesystem::file_size(o.csv) == 0;
      std::ofstream out(o.csv, std::ios::app);
      if (fresh) PrintCsvHeader(out);
      for (const Row& r : rows) PrintCsvRow(out, r);
    }
    // Same job, same seed: the same bits whatever the number of workers and the request sizing.
    std::map<int, std::string> reference;
    int mismatches = 0;
    for (const Row& r : rows) {
      auto [it, fresh] = reference.emplace(r.population, r.history);
      if (!fresh && it->second != r.history) {
        std::fprintf(stderr, "MISMATCH: population %d with %d workers (batch %d) differs from the first run\n",
                     r.population, r.workers, r.batch_size);
        ++mismatches;
      }
    }
    std::fprintf(stderr, "results identical across every run of each population: %s\n", mismatches ? "no" : "yes");
    std::printf("%d passed, %d failed\n", mismatches ? 0 : 1, mismatches ? 1 : 0);
    if (o.logs.find("scaling-bench-") != std::string::npos && mismatches == 0) std::filesystem::remove_all(o.logs);
    return mismatches ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "scaling_bench: %s\n", e.what());
    return 1;
  }
}
