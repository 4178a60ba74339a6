#include "report/job_text.h"

#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <ctime>
#include <stdexcept>

#include "common/job_state.h"
#include "quadsim/tuning_space.h"
#include "report/export.h"
#include "report/svg_plot.h"

namespace report {
namespace {

// Appends printf-formatted text.
__attribute__((format(printf, 2, 3))) void Add(std::string& out, const char* fmt, ...) {
  char buf[512];
  va_list ap;
  va_start(ap, fmt);
  const int n = std::vsnprintf(buf, sizeof buf, fmt, ap);
  va_end(ap);
  if (n < 0) return;
  if (static_cast<size_t>(n) < sizeof buf) {
    out.append(buf, static_cast<size_t>(n));
    return;
  }
  std::string big(static_cast<size_t>(n) + 1, '\0');
  va_start(ap, fmt);
  std::vsnprintf(big.data(), big.size(), fmt, ap);
  va_end(ap);
  out.append(big.data(), static_cast<size_t>(n));
}

std::string Num(const char* fmt, double v) {
  std::string s;
  Add(s, fmt, v);
  return s;
}

std::string G(double v) { return std::isfinite(v) ? Num("%.6g", v) : std::string("-"); }

double NumberField(const google::protobuf::Struct& s, const std::string& key) {
  auto it = s.fields().find(key);
  return it != s.fields().end() && it->second.has_number_value() ? it->second.number_value() : NAN;
}

}  // namespace

std::string RecordJson(const google::protobuf::Message& m) {
  google::protobuf::util::JsonPrintOptions o;
  o.preserve_proto_field_names = true;
  o.always_print_primitive_fields = true;
  std::string out;
  const auto st = google::protobuf::util::MessageToJsonString(m, &out, o);
  if (!st.ok()) throw std::runtime_error("cannot write a " + m.GetTypeName() + " as JSON: " + std::string(st.message()));
  return out;
}

std::string LocalTime(int64_t unix_ms) {
  if (unix_ms <= 0) return "-";
  const std::time_t t = static_cast<std::time_t>(unix_ms / 1000);
  std::tm tm{};
  localtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S", &tm);
  return buf;
}

std::string ClockDuration(double seconds) {
  const long long t = static_cast<long long>(seconds);
  std::string s;
  if (t >= 3600) {
    Add(s, "%lld:%02lld:%02lld", t / 3600, t / 60 % 60, t % 60);
  } else {
    Add(s, "%lld:%02lld", t / 60, t % 60);
  }
  return s;
}

ProgressLine ProgressLineOf(const tuner::v1::JobStatus& st, const tuner::v1::Progress* p, double wall_s,
                            size_t workers, uint64_t total_evals) {
  const tuner::v1::GenerationRecord latest = p ? p->latest() : tuner::v1::GenerationRecord{};
  const uint32_t gen = std::max(latest.generation(), st.generation());
  const uint32_t total = std::max<uint32_t>(1, st.generations());
  const uint64_t evals = std::max<uint64_t>(latest.evaluations(), st.evaluations());
  ProgressLine line;
  line.fraction = static_cast<double>(gen) / total;
  line.parts = {"gen " + std::to_string(gen) + "/" + std::to_string(total),
                "evals " + std::to_string(evals) + (total_evals ? "/" + std::to_string(total_evals) : ""),
                ClockDuration(wall_s), std::to_string(workers) + " workers"};
  if (st.state() != tuner::v1::Job::RUNNING) {
    line.parts.push_back("[" + std::string(common::JobStateName(st.state())) + "]");
  }
  // The best feasible f (monotone); before any feasible candidate, the best infeasible one, said so.
  if (p && latest.has_best_feasible_f()) {
    line.parts.push_back("best feasible f " + Num("%.6g", latest.best_feasible_f()));
  } else if (p && latest.has_best_infeasible_f()) {
    line.parts.push_back("no feasible yet (best infeasible f " + Num("%.6g", latest.best_infeasible_f()) + ")");
  } else if (p) {
    line.parts.push_back("best f " + Num("%.6g", latest.best_f()));
  }
  // The feasible share of the latest generation (each generation is one population).
  if (p && latest.generation() > 0 && (latest.has_best_feasible_f() || latest.has_best_infeasible_f())) {
    const double population = static_cast<double>(latest.evaluations()) / latest.generation();
    if (population > 0) {
      line.parts.push_back("feasible " + Num("%.0f", 100.0 * (1.0 - latest.infeasible() / population)) + " %");
    }
  }
  if (p && gen > 0 && gen < total) {
    line.parts.push_back("ETA " + ClockDuration(latest.elapsed_s() / gen * (total - gen)));
  }
  return line;
}

std::string StatusTable(const std::vector<tuner::v1::JobStatus>& statuses) {
  std::string out;
  Add(out, "%-14s %-22s %-11s %-16s %-6s %11s %13s %11s %-19s %-19s  %s\n", "job", "name", "state", "owner", "algo",
      "generation", "best f", "evaluations", "started", "finished", "message");
  for (const auto& s : statuses) {
    Add(out, "%-14s %-22s %-11s %-16s %-6s %5u/%-5u %13.6g %11llu %-19s %-19s  %s\n", s.job_id().c_str(),
        s.name().c_str(), common::JobStateName(s.state()), s.owner().empty() ? "-" : s.owner().c_str(),
        s.algorithm().c_str(), s.generation(), s.generations(), s.best_f(),
        static_cast<unsigned long long>(s.evaluations()), LocalTime(s.submitted_unix_ms()).c_str(),
        LocalTime(s.finished_unix_ms()).c_str(), s.message().c_str());
  }
  return out;
}

std::string WorkerTable(const std::vector<tuner::v1::WorkerStatus>& workers) {
  std::string out;
  Add(out, "%-20s %-20s %12s %9s %6s %12s  %s\n", "worker", "host", "threads", "capacity", "busy", "evaluated",
      "build");
  for (const auto& w : workers) {
    // Credited of announced: a worker is counted on for the threads it has shown it has.
    const std::string threads = std::to_string(w.credited_threads()) + "/" + std::to_string(w.threads());
    Add(out, "%-20s %-20s %12s %9u %6u %12llu  %s%s%s\n", w.worker_id().c_str(), w.host().c_str(), threads.c_str(),
        w.capacity(), w.in_flight(), static_cast<unsigned long long>(w.evaluated()), w.build().c_str(),
        w.compatible() ? "" : " (another build: gets no work)",
        w.quarantined().empty() ? "" : (" QUARANTINED: " + w.quarantined()).c_str());
  }
  return out;
}

std::string VerdictLine(const tuner::v1::Verdict& v) {
  std::string out = !v.feasible()          ? "NOT FEASIBLE"
                    : v.limits_size() == 0 ? "FEASIBLE only in that no flight diverged: the objective sets no limits"
                                           : "FEASIBLE: every limit met";
  for (const std::string& s : v.diverged()) out += "; diverged on " + s;
  auto one = [](const tuner::v1::LimitCheck& c) {
    const std::string unit = c.unit().empty() ? "" : " " + c.unit();
    const std::string cmp = c.met() ? c.comparison() : (c.comparison() == "<=" ? ">" : "<");
    char buf[256];
    std::snprintf(buf, sizeof buf, "%s %.4g%s %s %.4g%s%s%s", c.name().c_str(), c.value(), unit.c_str(), cmp.c_str(),
                  c.bound(), unit.c_str(), c.scenario().empty() ? "" : (" (" + c.scenario() + ")").c_str(),
                  !c.met() ? " VIOLATED" : c.binding() ? " [binding]" : "");
    return std::string(buf);
  };
  for (bool violated : {true, false}) {
    for (const auto& c : v.limits()) {
      if (c.met() != violated) out += "; " + one(c);
    }
  }
  return out;
}

std::string ResultText(const tuner::v1::JobRecord& r) {
  std::string out;
  // The verdict first: whether the best meets the objective's limits is what a reader needs before
  // any number.
  if (r.has_verdict()) out += "verdict: " + VerdictLine(r.verdict()) + "\n";
  // Why it ended, in words: the budget's stop reasons read as what happened.
  const std::string why = r.reason() == "generations"
                              ? " after its " + std::to_string(r.history().record_size()) + " generations"
                          : r.reason() == "evaluation budget" ? ", its evaluation budget spent"
                          : r.reason().empty()                ? ""
                                                              : ", " + r.reason();
  Add(out, "job %s (%s): %s%s\n", r.job_id().c_str(), r.name().c_str(), common::JobStateName(r.state()), why.c_str());
  Add(out, "%llu evaluations in %.1f s (%.0f evals/s), %d generations\n",
      static_cast<unsigned long long>(r.evaluations()), r.elapsed_s(),
      r.elapsed_s() > 0 ? r.evaluations() / r.elapsed_s() : 0.0, r.history().record_size());
  if (r.failed_requests() > 0 || r.lost_requests() > 0) {
    Add(out,
        "%llu requests could not be evaluated and were retried elsewhere, %llu were lost with their workers "
        "and reassigned\n",
        static_cast<unsigned long long>(r.failed_requests()), static_cast<unsigned long long>(r.lost_requests()));
    for (const auto& f : r.failures()) Add(out, "  %s\n", f.c_str());
  }
  if (r.audited() + r.audits_waived() + r.rewinds() > 0) {
    Add(out, "scores checked by a second worker: %llu agreed, %llu waived (no other worker to check them)%s\n",
        static_cast<unsigned long long>(r.audited()), static_cast<unsigned long long>(r.audits_waived()),
        r.rewinds() > 0 ? (", " + std::to_string(r.rewinds()) + " rewinds past a quarantined worker's scores").c_str()
                        : "");
  }
  if (!r.has_best()) return out + "no candidate was evaluated\n";
  Add(out, "best f = %.9g\n\nbest parameters (%s):\n", r.best_f(), r.tuning_preset().c_str());
  for (int i = 0; i < r.best_x_size() && i < r.free_names_size(); ++i) {
    Add(out, "  %-12s %12.6f%s", r.free_names(i).c_str(), r.best_x(i), i % 3 == 2 ? "\n" : "   ");
  }
  return out + "\n\n" + r.metrics_text();
}

std::string ParamsFileText(const tuner::v1::JobRecord& r) {
  std::string out;
  Add(out, "# job %s (%s), best f = %.9g; all 72 parameters, for quadsim --params-file\n", r.job_id().c_str(),
      r.name().c_str(), r.best_f());
  for (int i = 0; i < r.best_params_size(); ++i) {
    Add(out, "%.17g  # %s\n", r.best_params(i), quadsim::ParamName(i).c_str());
  }
  return out;
}

std::string ConvergenceSvg(const tuner::v1::JobRecord& r) {
  // The best feasible f so far (monotone) and, apart, the best infeasible one: the optimiser ranks
  // any feasible candidate above any infeasible one (spec §9), so its own best can rise when the
  // first feasible one is found. Records from before the split fall back to that best.
  Series best, infeasible, mean;
  best.name = "best feasible so far";
  infeasible.name = "best infeasible so far";
  infeasible.dashed = true;
  mean.name = "generation mean";
  mean.dashed = true;
  bool split = false;
  for (const auto& h : r.history().record()) split = split || h.has_best_feasible_f() || h.has_best_infeasible_f();
  if (!split) best.name = "best so far (feasible first)";
  for (const auto& h : r.history().record()) {
    if (!split || h.has_best_feasible_f()) {
      best.x.push_back(h.generation());
      best.y.push_back(split ? h.best_feasible_f() : h.best_f());
    }
    if (h.has_best_infeasible_f()) {
      infeasible.x.push_back(h.generation());
      infeasible.y.push_back(h.best_infeasible_f());
    }
    mean.x.push_back(h.generation());
    mean.y.push_back(h.mean_f());
  }
  Chart c;
  c.title = "job " + r.job_id() + " (" + r.name() + "): convergence (feasible candidates rank first)";
  c.x_label = "generation";
  c.y_label = "objective f";
  c.log_y = true;
  c.series = {best, mean};
  if (!infeasible.x.empty()) c.series.push_back(infeasible);
  return RenderSvg({c});
}

tuner::v1::ControllerExport ExportOf(const tuner::v1::JobRecord& r, const std::string& source) {
  if (!r.has_best()) throw std::invalid_argument("job " + r.job_id() + " has no evaluated candidate to export");
  ExportSource in;
  in.source = source;
  in.job_id = r.job_id();
  in.name = r.name();
  in.tuning_preset = r.tuning_preset();
  in.best_f = r.best_f();
  in.evaluations = r.evaluations();
  in.params.assign(r.best_params().begin(), r.best_params().end());
  in.free_names.assign(r.free_names().begin(), r.free_names().end());
  if (r.has_metrics()) in.metrics_json = RecordJson(r.metrics());
  if (r.has_controller()) {
    in.has_controller = true;
    in.controller = r.controller();
  }
  return MakeExport(in);
}

std::vector<ScenarioSummary> ScenarioSummaries(const google::protobuf::ListValue& metrics) {
  std::vector<ScenarioSummary> out;
  for (const auto& e : metrics.values()) {
    if (!e.has_struct_value()) continue;
    ScenarioSummary ss;
    const auto& f = e.struct_value().fields();
    if (auto it = f.find("scenario"); it != f.end()) ss.name = it->second.string_value();
    if (auto it = f.find("result"); it != f.end() && it->second.has_struct_value()) {
      const auto& r = it->second.struct_value();
      ss.f = NumberField(r, "f");
      const char* ax[3] = {"x", "y", "z"};
      for (const char* key : {"itae", "rms_error_m"}) {
        auto jt = r.fields().find(key);
        if (jt == r.fields().end() || !jt->second.has_struct_value()) continue;
        for (int a = 0; a < 3; ++a) {
          (std::string(key) == "itae" ? ss.itae : ss.rms)[a] = NumberField(jt->second.struct_value(), ax[a]);
        }
      }
    }
    out.push_back(ss);
  }
  return out;
}

std::string ComparisonText(const tuner::v1::JobRecord& a, const tuner::v1::JobRecord& b) {
  std::string out;
  auto row = [&](const std::string& k, const std::string& x, const std::string& y) {
    Add(out, "%-22s %24s %24s\n", k.c_str(), x.c_str(), y.c_str());
  };
  row("", a.job_id(), b.job_id());
  row("name", a.name(), b.name());
  row("state", common::JobStateName(a.state()), common::JobStateName(b.state()));
  row("termination", a.reason(), b.reason());
  row("best f", a.has_best() ? G(a.best_f()) : "-", b.has_best() ? G(b.best_f()) : "-");
  row("evaluations", std::to_string(a.evaluations()), std::to_string(b.evaluations()));
  row("generations", std::to_string(a.history().record_size()), std::to_string(b.history().record_size()));
  row("elapsed [s]", Num("%.1f", a.elapsed_s()), Num("%.1f", b.elapsed_s()));
  row("tuning space", a.tuning_preset(), b.tuning_preset());
  const auto sa = ScenarioSummaries(a.metrics()), sb = ScenarioSummaries(b.metrics());
  const char* ax[3] = {"x", "y", "z"};
  for (size_t i = 0; i < std::max(sa.size(), sb.size()); ++i) {
    const ScenarioSummary ea = i < sa.size() ? sa[i] : ScenarioSummary{}, eb = i < sb.size() ? sb[i] : ScenarioSummary{};
    const std::string sc = !ea.name.empty() ? ea.name : eb.name;
    row("[" + sc + "] f", G(ea.f), G(eb.f));
    for (int k = 0; k < 3; ++k) row("[" + sc + "] ITAE " + ax[k], G(ea.itae[k]), G(eb.itae[k]));
    for (int k = 0; k < 3; ++k) row("[" + sc + "] RMS " + std::string(ax[k]) + " [m]", G(ea.rms[k]), G(eb.rms[k]));
  }
  Add(out, "\n%-22s %24s %24s %12s\n", "parameter", a.job_id().c_str(), b.job_id().c_str(), "b - a");
  if (a.best_params_size() == b.best_params_size() && a.has_best() && b.has_best()) {
    for (int i = 0; i < a.best_params_size(); ++i) {
      if (a.best_params(i) == b.best_params(i)) continue;
      Add(out, "%-22s %24.9g %24.9g %12.4g\n", quadsim::ParamName(i).c_str(), a.best_params(i), b.best_params(i),
          b.best_params(i) - a.best_params(i));
    }
    out += "(parameters equal in both are not listed)\n";
  }
  return out;
}

std::string WriteResult(const tuner::v1::JobRecord& r, const ResultOutputs& o) {
  if (!o.params_out.empty()) WriteTextFile(o.params_out, ParamsFileText(r));
  if (!o.plot.empty()) WriteTextFile(o.plot, ConvergenceSvg(r));
  if (!o.export_format.empty()) {
    const std::string text = RenderExport(ExportOf(r, "tunectl"), ParseExportFormat(o.export_format, "--export"));
    if (o.export_out.empty()) return text;
    WriteTextFile(o.export_out, text);
    std::fprintf(stderr, "%s export written to %s\n", o.export_format.c_str(), o.export_out.c_str());
    return "";
  }
  if (o.json) return RecordJson(r) + "\n";
  std::string text = ResultText(r);
  if (!r.has_best()) return text;
  if (!o.params_out.empty()) text += "parameters written to " + o.params_out + " (quadsim --params-file)\n";
  if (!o.plot.empty()) text += "convergence plot written to " + o.plot + "\n";
  return text;
}

}  // namespace report
