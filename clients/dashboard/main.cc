// dashboard: a live web page over the tuning service's DDS topics (jobs, convergence, gains,
// search box, the tuned controller's responses, workers). It only reads the topics.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>

#include "cli/dds_options.h"
#include "dashboard/monitor.h"
#include "dashboard/server.h"

int main(int argc, char** argv) {
  CLI::App app{"dashboard: a live web page of the tuning service's jobs and workers (read-only)."};
  cli::DdsOptions dds;
  cli::AddDdsOptions(app, &dds);
  dashboard::ServerOptions opt;
  opt.assets_dir =
      (std::filesystem::read_symlink("/proc/self/exe").parent_path().parent_path() / "share" / "nlpid-tuner" /
       "dashboard")
          .string();
  app.add_option("--port", opt.port, "HTTP port (0: any free port)")->capture_default_str()->check(CLI::Range(0, 65535));
  app.add_option("--bind", opt.bind_address, "Address to listen on")->capture_default_str();
  app.add_option("--assets", opt.assets_dir, "Directory of the page's files")->capture_default_str();
  std::string port_file;
  app.add_option("--port-file", port_file, "Write the port listened on to this file once serving");
  CLI11_PARSE(app, argc, argv);
  cli::ApplyDdsOptions(dds);
  opt.domain = dds.domain;

  return cli::ServeUntilSignalled("dashboard", [&](cli::Shutdown& shutdown) {
    const std::atomic<bool>& stop = shutdown.flag();
    dashboard::Monitor monitor(dds.domain);
    dashboard::Server server(opt);
    server.Start();
    std::printf("dashboard for DDS domain %u at http://%s:%d/\n", dds.domain,
                opt.bind_address == "0.0.0.0" ? "127.0.0.1" : opt.bind_address.c_str(), server.port());
    std::fflush(stdout);
    if (!port_file.empty()) {
      const std::string tmp = port_file + ".tmp";
      if (FILE* f = std::fopen(tmp.c_str(), "w")) {
        std::fprintf(f, "%d\n", server.port());
        std::fclose(f);
        std::rename(tmp.c_str(), port_file.c_str());
      }
    }
    while (!stop) {
      monitor.Wait(std::chrono::milliseconds(100));
      server.Update([&](dashboard::Model* m) { monitor.Drain(m); });
    }
    server.Stop();
  });
}
