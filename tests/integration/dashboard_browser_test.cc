// The dashboard in a real headless Chromium (Debian's chromium and chromium-driver, driven over
// WebDriver): a running job's generation advances on the page, and the finished job shows its
// result and the tuned controller's responses. Screenshots land in the test's log directory.
#include <google/protobuf/struct.pb.h>
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <fstream>

#include "common/json_writer.h"
#include "harness.h"
#include "report/job_text.h"
#include "service/client.h"

namespace {

using namespace std::chrono_literals;
namespace pb = google::protobuf;

int FreePort() {
  const int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a);
  socklen_t len = sizeof a;
  getsockname(s, reinterpret_cast<sockaddr*>(&a), &len);
  const int port = ntohs(a.sin_port);
  close(s);
  return port;
}

std::string Base64Decode(const std::string& in) {
  std::string out;
  int val = 0, bits = -8;
  for (unsigned char c : in) {
    int d;
    if (c >= 'A' && c <= 'Z') d = c - 'A';
    else if (c >= 'a' && c <= 'z') d = c - 'a' + 26;
    else if (c >= '0' && c <= '9') d = c - '0' + 52;
    else if (c == '+') d = 62;
    else if (c == '/') d = 63;
    else continue;
    val = (val << 6) | d;
    bits += 6;
    if (bits >= 0) {
      out.push_back(static_cast<char>((val >> bits) & 0xff));
      bits -= 8;
    }
  }
  return out;
}

// A minimal WebDriver client: a session of a headless Chromium that never downloads anything.
class Browser {
 public:
  Browser(int driver_port, const std::string& profile_dir) : http_("127.0.0.1", driver_port) {
    http_.set_read_timeout(60, 0);
    common::JsonWriter w;
    w.BeginObject().Key("capabilities").BeginObject().Key("alwaysMatch").BeginObject();
    w.Field("browserName", "chrome");
    w.Key("goog:chromeOptions").BeginObject().Field("binary", "/usr/bin/chromium");
    w.ArrayField("args", std::vector<std::string>{"--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                                                  "--no-first-run", "--disable-background-networking",
                                                  "--disable-component-update", "--disable-sync",
                                                  "--disable-dev-shm-usage", "--window-size=1400,2400",
                                                  "--user-data-dir=" + profile_dir});
    w.EndObject().EndObject().EndObject().EndObject();
    const pb::Value v = Call("POST", "/session", w.str());
    session_ = v.struct_value().fields().at("sessionId").string_value();
  }
  ~Browser() {
    if (!session_.empty()) http_.Delete(("/session/" + session_).c_str());
  }
  bool ok() const { return !session_.empty(); }
  void Go(const std::string& url) {
    common::JsonWriter w;
    w.BeginObject().Field("url", url).EndObject();
    Call("POST", "/session/" + session_ + "/url", w.str());
  }
  // Runs `script` (which returns a string) in the page.
  std::string Eval(const std::string& script) {
    common::JsonWriter w;
    w.BeginObject().Field("script", script).Key("args").BeginArray().EndArray().EndObject();
    const pb::Value v = Call("POST", "/session/" + session_ + "/execute/sync", w.str());
    return v.has_string_value() ? v.string_value() : "";
  }
  void Screenshot(const std::string& path) {
    const pb::Value v = Call("GET", "/session/" + session_ + "/screenshot", "");
    std::ofstream(path, std::ios::binary) << Base64Decode(v.string_value());
  }

 private:
  // The "value" of a WebDriver answer; a null value when the call failed.
  pb::Value Call(const std::string& method, const std::string& path, const std::string& body) {
    auto res = method == "GET" ? http_.Get(path.c_str()) : http_.Post(path.c_str(), body, "application/json");
    pb::Value out;
    if (!res) {
      ADD_FAILURE() << method << " " << path << ": no answer from chromedriver";
      return out;
    }
    pb::Struct s;
    if (!pb::util::JsonStringToMessage(res->body, &s).ok() || res->status != 200) {
      ADD_FAILURE() << method << " " << path << ": " << res->status << " " << res->body.substr(0, 500);
      return out;
    }
    return s.fields().at("value");
  }

  httplib::Client http_;
  std::string session_;
};

// What the page shows for the selected job: state, generation, result visible, plots loaded.
const char* kProbe = R"(
  const job = document.getElementById('job');
  const imgs = [...document.querySelectorAll('#plots img')];
  return [job && !job.hidden ? job.dataset.state : '', job ? job.dataset.generation : '',
          document.getElementById('result').hidden ? 'no-result' : 'result',
          imgs.length + ':' + imgs.filter((i) => i.complete && i.naturalWidth > 0).length,
          document.getElementById('workers').tBodies[0].rows.length,
          document.getElementById('connection').textContent].join('|');)";

TEST(DashboardBrowser, ShowsAJobAdvancingAndItsResult) {
  if (!std::filesystem::exists("/usr/bin/chromium") || !std::filesystem::exists("/usr/bin/chromedriver")) {
    GTEST_SKIP() << "chromium and chromium-driver are not installed (deploy/install-deps.sh installs them)";
  }
  harness::System sys("dashboard-browser");
  auto coord = sys.Coordinator();
  auto worker = sys.Worker("w0", 1);
  const std::string port_file = sys.LogPath("dashboard.port");
  harness::Proc dash({sys.Bin("dashboard"), "--domain", std::to_string(sys.domain()), "--port", "0", "--port-file",
                      port_file},
                     sys.LogPath("dashboard.log"));
  const int driver_port = FreePort();
  harness::Proc driver({"/usr/bin/chromedriver", "--port=" + std::to_string(driver_port)},
                       sys.LogPath("chromedriver.log"));
  int port = 0;
  for (int i = 0; i < 200 && port == 0; ++i) {
    std::ifstream(port_file) >> port;
    if (port == 0) std::this_thread::sleep_for(50ms);
  }
  ASSERT_GT(port, 0) << dash.Log();
  {
    httplib::Client probe("127.0.0.1", driver_port);
    bool up = false;
    for (int i = 0; i < 200 && !up; ++i) {
      up = static_cast<bool>(probe.Get("/status"));
      if (!up) std::this_thread::sleep_for(50ms);
    }
    ASSERT_TRUE(up) << driver.Log();
  }

  service::Client client(sys.domain());
  ASSERT_TRUE(client.Connect(20s));
  const std::string profile = sys.LogPath("chromium-profile");
  std::filesystem::create_directories(profile);
  Browser browser(driver_port, profile);
  ASSERT_TRUE(browser.ok());
  browser.Go("http://127.0.0.1:" + std::to_string(port) + "/");

  // Long enough (60 generations of 60-s simulations) for several generations to be seen running.
  const std::string id = client.Submit(
      "name: \"browser-test\"\nscenario { trajectory { preset: \"helical\" } t_final_s: 60 }\n"
      "optimizer { algorithm: \"dgwoa\" population: 16 generations: 60 seed: 3 }\n");
  uint32_t first_running_gen = 0, later_running_gen = 0;
  bool shot_running = false;
  std::string last;
  const auto deadline = std::chrono::steady_clock::now() + 240s;
  while (std::chrono::steady_clock::now() < deadline) {
    last = browser.Eval(kProbe);
    std::vector<std::string> f;
    std::stringstream ss(last);
    for (std::string x; std::getline(ss, x, '|');) f.push_back(x);
    ASSERT_EQ(f.size(), 6u) << last;
    if (f[0] == "running") {
      const uint32_t g = static_cast<uint32_t>(std::stoul(f[1].empty() ? "0" : f[1]));
      if (first_running_gen == 0 && g >= 1) {
        first_running_gen = g;
      } else if (first_running_gen > 0 && g > first_running_gen) {
        later_running_gen = g;
        if (!shot_running && g >= first_running_gen + 2) {
          browser.Screenshot(sys.LogPath("dashboard-running.png"));
          shot_running = true;
        }
      }
    }
    if (f[0] == "done" && f[2] == "result" && f[3] == "4:4") break;
    std::this_thread::sleep_for(150ms);
  }
  EXPECT_GE(first_running_gen, 1u) << last;
  EXPECT_GT(later_running_gen, first_running_gen) << "the page never showed the generation advance: " << last;
  EXPECT_TRUE(last.rfind("done|60|result|4:4|1|live", 0) == 0) << last;

  // The page's numbers are the service's: the job row carries the result's best f.
  ASSERT_TRUE(client.WaitUntil([&] { return client.Result(id).has_value(); }, 20s));
  const std::string row = browser.Eval("return document.querySelector('#jobs tbody tr').innerText;");
  EXPECT_NE(row.find(id), std::string::npos) << row;
  EXPECT_NE(row.find("60/60"), std::string::npos) << row;
  // The result leads with the verdict tunectl prints.
  const std::string verdict = browser.Eval("return document.getElementById('verdict').innerText;");
  ASSERT_TRUE(client.Result(id)->has_verdict());
  EXPECT_EQ(verdict, "verdict: " + report::VerdictLine(client.Result(id)->verdict())) << verdict;
  const std::string gains = browser.Eval("return document.getElementById('gains').innerText;");
  EXPECT_NE(gains.find("K11"), std::string::npos) << gains;
  const std::string shot = sys.LogPath("dashboard-done.png");
  browser.Screenshot(shot);
  std::ifstream png(shot, std::ios::binary);
  char sig[8] = {0};
  png.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  EXPECT_GT(std::filesystem::file_size(shot), 20000u);
  std::printf("screenshots: %s, %s\n", shot.c_str(), sys.LogPath("dashboard-running.png").c_str());
}

}  // namespace
