#include "dashboard/server.h"

#include <sys/socket.h>

#include <httplib.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "quadsim/evaluate.h"
#include "report/plots.h"
#include "report/report.h"

namespace dashboard {
namespace {

using Clock = std::chrono::steady_clock;

int64_t NowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string MimeOf(const std::string& path) {
  auto ends = [&](const char* s) {
    const std::string e(s);
    return path.size() >= e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0;
  };
  if (ends(".html")) return "text/html; charset=utf-8";
  if (ends(".js")) return "text/javascript; charset=utf-8";
  if (ends(".css")) return "text/css; charset=utf-8";
  if (ends(".svg")) return "image/svg+xml";
  return "application/octet-stream";
}

}  // namespace

Server::Server(ServerOptions options) : options_(std::move(options)), http_(std::make_unique<httplib::Server>()) {
  // Every open page holds one thread for its event stream; leave room for a few dozen of them.
  http_->new_task_queue = [] { return new httplib::ThreadPool(48); };
}

Server::~Server() { Stop(); }

void Server::Start() {
  const std::filesystem::path assets = options_.assets_dir;
  for (const char* f : {"index.html", "dashboard.js", "uPlot.iife.min.js"}) {
    if (!std::filesystem::exists(assets / f)) {
      throw std::runtime_error("dashboard assets: '" + (assets / f).string() +
                               "' is missing (build the dashboard target, which runs deploy/vendor-web.sh)");
    }
  }
  auto file = [assets](const std::string& name, httplib::Response& res) {
    // Only the flat asset names are served; a path with a separator is not one of ours.
    if (name.find('/') != std::string::npos || name.find("..") != std::string::npos) {
      res.status = 404;
      return;
    }
    std::ifstream in(assets / name, std::ios::binary);
    if (!in) {
      res.status = 404;
      return;
    }
    std::stringstream s;
    s << in.rdbuf();
    res.set_content(s.str(), MimeOf(name).c_str());
  };
  http_->Get("/", [file](const httplib::Request&, httplib::Response& res) { file("index.html", res); });
  http_->Get(R"(/assets/([A-Za-z0-9._-]+))", [file](const httplib::Request& req, httplib::Response& res) {
    file(req.matches[1], res);
  });
  http_->Get("/api/state", [this](const httplib::Request&, httplib::Response& res) {
    res.set_content(StateJson(), "application/json");
  });
  http_->Get("/api/events", [this](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-cache");
    auto last = std::make_shared<uint64_t>(~0ull);
    res.set_chunked_content_provider("text/event-stream", [this, last](size_t, httplib::DataSink& sink) {
      std::string json;
      {
        std::unique_lock<std::mutex> lock(mu_);
        // Wake on a change or every 10 s for a keep-alive; at most about five pushes a second.
        changed_.wait_for(lock, std::chrono::seconds(10), [&] { return stopping_ || model_.version() != *last; });
        if (stopping_) return false;
        if (model_.version() != *last) {
          *last = model_.version();
          json = model_.StateJson(NowNs());
        }
      }
      const std::string msg = json.empty() ? std::string(": keep-alive\n\n") : "event: state\ndata: " + json + "\n\n";
      if (!sink.write(msg.data(), msg.size())) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      return !stopping_;
    });
  });
  http_->Get(R"(/api/jobs/([A-Za-z0-9_-]+)/plots/(path|tracking|errors|inputs)\.svg)",
             [this](const httplib::Request& req, httplib::Response& res) {
               int scenario = 0;
               if (req.has_param("scenario")) scenario = std::atoi(req.get_param_value("scenario").c_str());
               const std::string svg = Plot(req.matches[1], scenario, req.matches[2]);
               if (svg.empty()) {
                 res.status = 404;
                 res.set_content("no finished job with a known specification and scenario", "text/plain");
                 return;
               }
               res.set_content(svg, "image/svg+xml");
             });
  // cpp-httplib's default sets SO_REUSEPORT, with which a second dashboard binds the same port and
  // the kernel shares requests between the two (two users on one machine saw each other's
  // jobs). SO_REUSEADDR alone allows a quick restart and refuses a port another socket listens on.
  http_->set_socket_options([](int sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  port_ = options_.port == 0 ? http_->bind_to_any_port(options_.bind_address)
                             : (http_->bind_to_port(options_.bind_address, options_.port) ? options_.port : -1);
  if (port_ <= 0) {
    throw std::runtime_error("dashboard: cannot listen on " + options_.bind_address + ":" +
                             std::to_string(options_.port) + " (taken by another program? choose one with --port)");
  }
  thread_ = std::thread([this] { http_->listen_after_bind(); });
  // httplib's stop() does nothing until its loop runs: a Stop() right after Start() (a test, a
  // SIGTERM at start-up) would otherwise leave the thread in accept() and the join waiting for
  // ever. Start returns once the server is running (bounded: the thread only has to begin).
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!http_->is_running() && std::chrono::steady_clock::now() < until) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
}

void Server::Stop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard<std::mutex> lock(mu_);
    stopping_ = true;
  }
  changed_.notify_all();
  http_->stop();
  thread_.join();
}

std::string Server::StateJson() {
  std::lock_guard<std::mutex> lock(mu_);
  return model_.StateJson(NowNs());
}

std::string Server::Plot(const std::string& job_id, int scenario, const std::string& kind) {
  std::shared_ptr<const tuning::TuningJob> job;
  std::vector<double> params;
  std::string name;
  {
    std::lock_guard<std::mutex> lock(mu_);
    const JobView* v = model_.Job(job_id);
    if (!v || !v->job || !v->result || !v->result->has_best()) return "";
    job = v->job;
    params.assign(v->result->best_params().begin(), v->result->best_params().end());
    name = v->status.name();
  }
  if (scenario < 0 || scenario >= static_cast<int>(job->scenarios.size()) ||
      params.size() != static_cast<size_t>(quadsim::kNumParams)) {
    return "";
  }
  const std::string key = job_id + "/" + std::to_string(scenario) + "/" + kind;
  std::lock_guard<std::mutex> lock(plot_mu_);
  if (auto it = plot_cache_.find(key); it != plot_cache_.end()) return it->second;
  // The same simulation the workers ran for the best candidate, now with its trace kept.
  const quadsim::Scenario& sc = job->scenarios[scenario];
  quadsim::Params p{};
  std::copy(params.begin(), params.end(), p.begin());
  const auto prepared = quadsim::Prepare(sc);
  const quadsim::DetailedResult r = quadsim::EvaluateDetailed(*prepared, p, true);
  // Every 10th step of a 1-ms simulation is plenty for a picture.
  std::vector<quadsim::TraceRow> trace;
  for (size_t k = 0; k < r.trace.size(); k += 10) trace.push_back(r.trace[k]);
  const std::string title = name + " on " + sc.name;
  const std::string base = job_id + "/" + std::to_string(scenario) + "/";
  plot_cache_[base + "path"] = report::PathSvg(trace, title);
  plot_cache_[base + "tracking"] = report::TrajectorySvg(trace, title);
  plot_cache_[base + "errors"] = report::TrackingErrorSvg(trace, r.steps, title);
  plot_cache_[base + "inputs"] = report::ControlInputsSvg(trace, sc.plant, title);
  return plot_cache_[key];
}

}  // namespace dashboard
