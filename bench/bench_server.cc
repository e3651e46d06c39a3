// The platform over loopback: a real `skinmap serve` process and clients in this one.
//   upload throughput of a 200 MiB bundle against a plain file copy (same run, same disk),
//   request latency p50/p99 of metadata routes and of reslices under 20 concurrent clients,
//   WebSocket fan-out of job events to 50 subscribers, the server's memory.
// The load is bounded (fixed request counts) and goes to 127.0.0.1 only.
//
// Usage: bench_server [--upload-mb N] [--results DIR]   (env SKINMAP_BINARY: the skinmap to run)
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <random>
#include <regex>
#include <thread>

#include "bench/harness/bench_report.h"
#include "engine/io/archive_write.h"
#include "storage/sha256.h"
#include "tests/server/http_client.h"

namespace {

namespace fs = std::filesystem;
using namespace skinmap;
using testing::HttpClient;
using testing::HttpReply;
using testing::WsClient;
using Clock = std::chrono::steady_clock;

std::string run_capture(const std::vector<std::string>& args) {
  int out[2];
  if (::pipe(out) != 0) throw std::runtime_error("pipe");
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::close(out[0]);
    ::close(out[1]);
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(out[1]);
  std::string text;
  char buffer[4096];
  ssize_t n = 0;
  while ((n = ::read(out[0], buffer, sizeof buffer)) > 0) text.append(buffer, static_cast<std::size_t>(n));
  ::close(out[0]);
  int status = 0;
  ::waitpid(pid, &status, 0);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error("failed: " + args[1]);
  return text;
}

struct ServeProcess {
  pid_t pid = -1;
  int port = 0;
  ~ServeProcess() {
    if (pid > 0) {
      ::kill(pid, SIGTERM);
      ::waitpid(pid, nullptr, 0);
    }
  }
};

void start_serve(ServeProcess& p, const std::string& binary, const fs::path& data) {
  int out[2];
  if (::pipe(out) != 0) throw std::runtime_error("pipe");
  p.pid = ::fork();
  if (p.pid == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::close(out[0]);
    ::close(out[1]);
    const std::string d = data.string();
    execl(binary.c_str(), binary.c_str(), "serve", "--data", d.c_str(), "--port", "0", "--workers", "1", "--rate",
          "1000000", "--burst", "1000000", nullptr);
    ::_exit(127);
  }
  ::close(out[1]);
  std::string line;
  char c = 0;
  while (::read(out[0], &c, 1) == 1 && c != '\n') line.push_back(c);
  ::close(out[0]);
  p.port = std::atoi(line.c_str() + line.rfind(':') + 1);
  if (p.port <= 0) throw std::runtime_error("serve printed no URL: " + line);
}

double proc_status_mib(pid_t pid, const char* key) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(key, 0) == 0) return std::atof(line.c_str() + std::strlen(key) + 1) / 1024.0;
  }
  return 0;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

std::map<std::string, std::string> auth(const std::string& token) { return {{"Authorization", "Bearer " + token}}; }

// `clients` threads, each with its own keep-alive connection, each sending `per_client`
// requests made by `target(client, i)`; returns every latency in ms.
std::vector<double> load(int port, const std::string& token, int clients, int per_client,
                         const std::function<std::string(int, int)>& target, std::atomic<int>& errors) {
  std::vector<std::vector<double>> per(clients);
  std::vector<std::thread> threads;
  for (int c = 0; c < clients; ++c) {
    threads.emplace_back([&, c] {
      HttpClient http("127.0.0.1", port);
      for (int i = 0; i < per_client; ++i) {
        const auto t0 = Clock::now();
        const HttpReply r = http.request("GET", target(c, i), "", auth(token));
        per[c].push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        if (r.status != 200 && errors++ == 0) {
          std::fprintf(stderr, "bench_server: %s answered %d: %s\n", target(c, i).c_str(), r.status, r.body.c_str());
        }
      }
    });
  }
  for (auto& t : threads) t.join();
  std::vector<double> all;
  for (auto& v : per) all.insert(all.end(), v.begin(), v.end());
  return all;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path results = bench::default_results_dir();
  int upload_mb = 200;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--results") && i + 1 < argc) results = argv[++i];
    if (!std::strcmp(argv[i], "--upload-mb") && i + 1 < argc) upload_mb = std::atoi(argv[++i]);
  }
  // SKINMAP_BINARY: another build's skinmap (e.g. before a change), measured the same way.
  const std::string binary = std::getenv("SKINMAP_BINARY") ? std::getenv("SKINMAP_BINARY") : SKINMAP_BINARY_DEFAULT;
  const fs::path work = fs::temp_directory_path() / ("skinmap-bench-server-" + std::to_string(::getpid()));
  fs::create_directories(work);
  bench::BenchReport report("server", "skinmap serve over loopback: uploads, latency under 20 clients, WebSocket fan-out");
  report.set_parameter("upload_mib", upload_mb);
  report.set_parameter("note", "2-core machine shared with other builds while measured; client and server on the same cores");
  {
    const std::string token = [&] {
      std::string t = run_capture({binary, "clinic", "add", "Bench", "--data", (work / "data").string()});
      return t.substr(0, t.find('\n'));
    }();
    ServeProcess serve;
    start_serve(serve, binary, work / "data");
    HttpClient http("127.0.0.1", serve.port);
    const std::int64_t patient =
        http.request("POST", "/api/v1/patients", R"({"external_id":"B1"})", auth(token)).json()["id"];
    const std::int64_t visit =
        http.request("POST", "/api/v1/patients/" + std::to_string(patient) + "/visits", "{}", auth(token)).json()["id"];

    // A reconstructed session for the reslice and WebSocket phases.
    run_capture({binary, "-q", "simulate", "--out", (work / "session").string(), "--frames", "6", "--length-mm", "12"});
    write_bundle_archive(work / "session", work / "session.tar", BundleArchiveFormat::kTar);
    std::string bundle;
    {
      std::ifstream in(work / "session.tar", std::ios::binary);
      bundle.assign(std::istreambuf_iterator<char>(in), {});
    }
    double last_put_s = 0;  // the final PUT: its bytes, then the server's SHA-256 and validation
    auto upload = [&](const std::string& bytes, std::size_t chunk, const std::string& then_queue,
                      const std::string& sha256 = "") {
      nlohmann::json declare = {{"size", bytes.size()}, {"sha256", sha256.empty() ? storage::sha256_hex(bytes) : sha256}};
      if (!then_queue.empty()) declare["then_queue"] = then_queue;
      const std::int64_t id = http.request("POST", "/api/v1/visits/" + std::to_string(visit) + "/uploads",
                                           declare.dump(), auth(token)).json()["id"];
      HttpReply last;
      for (std::size_t off = 0; off < bytes.size(); off += chunk) {
        auto h = auth(token);
        h["Upload-Offset"] = std::to_string(off);
        const auto p0 = Clock::now();
        last = http.request_bytes("PUT", "/api/v1/uploads/" + std::to_string(id), bytes.data() + off,
                                  std::min(chunk, bytes.size() - off), h);
        last_put_s = std::chrono::duration<double>(Clock::now() - p0).count();
      }
      return last;
    };
    const nlohmann::json accepted = upload(bundle, 1 << 20, "reconstruct").json();
    const std::int64_t session = accepted["session"]["id"];
    const std::int64_t job_x = accepted["job"]["id"];
    // Y waits behind X (one worker), so cancel/retry on it publish events without running it.
    const std::int64_t job_y = http.request("POST", "/api/v1/jobs", nlohmann::json{{"session_id", session}}.dump(),
                                            auth(token)).json()["id"];

    // WebSocket fan-out: 50 subscribers of Y; each round one state change is published.
    {
      const int subscribers = 50;
      const int rounds = 20;
      std::vector<std::unique_ptr<WsClient>> ws;
      for (int i = 0; i < subscribers; ++i) {
        ws.push_back(std::make_unique<WsClient>("127.0.0.1", serve.port, token));
        ws.back()->receive(std::chrono::seconds(10));  // hello
        ws.back()->send({{"type", "subscribe"}, {"job_id", job_y}});
        ws.back()->receive(std::chrono::seconds(10));  // subscribed
      }
      std::vector<double> latencies;
      int missing = 0;
      for (int r = 0; r < rounds; ++r) {
        const auto t0 = Clock::now();
        http.request("POST", "/api/v1/jobs/" + std::to_string(job_y) + (r % 2 == 0 ? "/cancel" : "/retry"), "",
                     auth(token));
        for (auto& c : ws) {
          if (c->receive(std::chrono::seconds(10))) {
            latencies.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
          } else {
            ++missing;
          }
        }
      }
      report.add({"ws fan-out to 50: delivery p50", percentile(latencies, 0.5), "ms", "",
                  "from the POST that changes the job to receipt, 20 rounds x 50 subscribers"});
      report.add({"ws fan-out to 50: delivery max", percentile(latencies, 1.0), "ms", "", ""});
      report.add({"ws fan-out to 50: messages missing", static_cast<double>(missing), "", "", ""});
      report.add({"server memory with 50 ws clients (VmRSS)", proc_status_mib(serve.pid, "VmRSS:"), "MiB", "", ""});
    }
    http.request("POST", "/api/v1/jobs/" + std::to_string(job_y) + "/cancel", "", auth(token));
    for (int i = 0; i < 600; ++i) {
      const std::string state = http.request("GET", "/api/v1/jobs/" + std::to_string(job_x), "", auth(token)).json()["state"];
      if (state != "queued" && state != "running") break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    const nlohmann::json x = http.request("GET", "/api/v1/jobs/" + std::to_string(job_x), "", auth(token)).json();
    if (x["state"] != "succeeded") std::fprintf(stderr, "bench_server: reconstruction job %s\n", x.dump().c_str());
    std::int64_t volume = 0;
    const nlohmann::json artifacts =
        http.request("GET", "/api/v1/jobs/" + std::to_string(job_x) + "/artifacts", "", auth(token)).json();
    for (const auto& a : artifacts["artifacts"]) {
      if (a["kind"] == "volume") volume = a["id"];
    }

    // Upload throughput against a plain copy of the same bytes on the same disk.
    {
      std::string big(static_cast<std::size_t>(upload_mb) << 20, '\0');
      std::mt19937_64 rng(7);
      for (std::size_t i = 0; i + 8 <= big.size(); i += 8) {
        const std::uint64_t v = rng();
        std::memcpy(&big[i], &v, 8);
      }
      const fs::path src = work / "big.bin";
      {
        std::ofstream out(src, std::ios::binary);
        out.write(big.data(), static_cast<std::streamsize>(big.size()));
      }
      const auto c0 = Clock::now();
      fs::copy_file(src, work / "big.copy", fs::copy_options::overwrite_existing);
      ::sync();
      const double copy_s = std::chrono::duration<double>(Clock::now() - c0).count();
      // The client hashes before it declares the upload (as the browser does), untimed.
      const std::string big_sha = storage::sha256_hex(big);
      const auto u0 = Clock::now();
      const HttpReply last = upload(big, 64 << 20, "", big_sha);
      const double upload_s = std::chrono::duration<double>(Clock::now() - u0).count();
      const double mib = static_cast<double>(upload_mb);
      report.add({"upload: last 64 MiB chunk incl. server SHA-256 + validation", last_put_s, "s", "", ""});
      report.add({"file copy + sync", mib / copy_s, "MiB/s", "", "std::filesystem::copy_file of the same bytes"});
      report.add_with_ratio({"upload in 64 MiB chunks", mib / upload_s, "MiB/s", "file copy + sync",
                             "streamed to disk, then SHA-256 and validation (random bytes: answered " +
                                 std::to_string(last.status) + ")"});
      fs::remove(src);
      fs::remove(work / "big.copy");
    }

    // Latency under 20 concurrent clients.
    std::atomic<int> errors{0};
    const auto meta = load(serve.port, token, 20, 100, [&](int, int i) {
      static const std::string routes[] = {"/api/v1/patients", "/api/v1/patients/" + std::to_string(patient),
                                           "/api/v1/jobs/" + std::to_string(job_x),
                                           "/api/v1/visits/" + std::to_string(visit) + "/sessions"};
      return routes[i % 4];
    }, errors);
    report.add({"metadata routes, 20 clients: p50", percentile(meta, 0.5), "ms", "", "2000 GETs of 4 routes"});
    report.add({"metadata routes, 20 clients: p99", percentile(meta, 0.99), "ms", "", ""});
    const std::string base = "/api/v1/artifacts/" + std::to_string(volume) + "/reslice?normal=1,0,0&x_axis=0,0,1&pixel_mm=0.1&width=256&height=256&center=";
    const auto miss = load(serve.port, token, 20, 5, [&](int c, int i) {
      return base + std::to_string(0.01 * (c * 5 + i)) + ",48,45";
    }, errors);
    report.add({"reslice 256x256 rendered, 20 clients: p50", percentile(miss, 0.5), "ms", "", "100 distinct planes"});
    report.add({"reslice 256x256 rendered, 20 clients: p99", percentile(miss, 0.99), "ms", "", ""});
    const auto hit = load(serve.port, token, 20, 50, [&](int c, int i) {
      return base + std::to_string(0.01 * ((c * 50 + i) % 100)) + ",48,45";
    }, errors);
    report.add({"reslice 256x256 cached, 20 clients: p50", percentile(hit, 0.5), "ms", "", "1000 requests of the same 100 planes"});
    report.add({"reslice 256x256 cached, 20 clients: p99", percentile(hit, 0.99), "ms", "", ""});
    report.add({"requests not answered 200", static_cast<double>(errors.load()), "", "", ""});
    report.add({"server peak memory (VmHWM)", proc_status_mib(serve.pid, "VmHWM:"), "MiB", "",
                "includes the reconstruction job and the 200 MiB upload"});
  }
  std::error_code ec;
  fs::remove_all(work, ec);
  report.write(results);
  for (const auto& f : report.figures()) std::printf("%-50s %10.2f %s\n", f.name.c_str(), f.value, f.unit.c_str());
  return 0;
}
