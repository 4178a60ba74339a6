// The dashboard's web server: the page and its assets, the state as JSON, pushed updates as
// server-sent events, and the tuned controller's responses as SVG pictures.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "dashboard/model.h"

namespace httplib {
class Server;
}

namespace dashboard {

struct ServerOptions {
  std::string bind_address = "127.0.0.1";
  int port = 8080;          // 0: any free port
  std::string assets_dir;   // index.html, dashboard.js, uPlot
  uint32_t domain = 0;      // shown on the page
};

class Server {
 public:
  explicit Server(ServerOptions options);
  ~Server();
  // Binds; throws std::runtime_error naming the address when the port is taken.
  void Start();
  int port() const { return port_; }
  // Runs `f` on the model under the lock and pushes a new state if it changed.
  template <class F>
  void Update(F&& f) {
    std::lock_guard<std::mutex> lock(mu_);
    const uint64_t before = model_.version();
    f(&model_);
    if (model_.version() != before) changed_.notify_all();
  }
  void Stop();

 private:
  std::string StateJson();
  // Simulates the job's best parameters on scenario `index`; empty when there is nothing to draw.
  std::string Plot(const std::string& job_id, int scenario, const std::string& kind);

  ServerOptions options_;
  std::unique_ptr<httplib::Server> http_;
  std::thread thread_;
  int port_ = 0;
  std::mutex mu_;
  std::condition_variable changed_;
  Model model_;
  std::atomic<bool> stopping_{false};
  std::mutex plot_mu_;
  std::map<std::string, std::string> plot_cache_;
};

}  // namespace dashboard
