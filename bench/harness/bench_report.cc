#include "bench/harness/bench_report.h"

#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <sstream>
#include <thread>

#include "engine/core/error.h"
#include "engine/core/file_util.h"

namespace skinmap::bench {
namespace fs = std::filesystem;
namespace {

std::string run_and_capture(const std::string& command) {
  std::string output;
  if (FILE* pipe = ::popen(command.c_str(), "r")) {
    char buffer[256];
    while (std::fgets(buffer, sizeof buffer, pipe) != nullptr) output += buffer;
    ::pclose(pipe);
  }
  while (!output.empty() && (output.back() == '\n' || output.back() == ' ')) output.pop_back();
  return output;
}

std::string now_utc() {
  const std::time_t now = std::time(nullptr);
  std::tm utc{};
  ::gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

std::string format_value(double value) {
  std::ostringstream out;
  const double magnitude = std::abs(value);
  if (magnitude != 0.0 && (magnitude >= 1e6 || magnitude < 1e-3)) out << std::setprecision(3) << std::scientific << value;
  else if (magnitude >= 100.0) out << std::fixed << std::setprecision(1) << value;
  else out << std::fixed << std::setprecision(3) << value;
  return out.str();
}

}  // namespace

BenchReport::BenchReport(std::string name, std::string description)
    : name_(std::move(name)), description_(std::move(description)) {}

const Figure* BenchReport::find(const std::string& name) const {
  for (const Figure& f : figures_)
    if (f.name == name) return &f;
  return nullptr;
}

void BenchReport::add(Figure figure) { figures_.push_back(std::move(figure)); }

void BenchReport::add_with_ratio(Figure figure) {
  const Figure* base = find(figure.baseline);
  if (base == nullptr) {
    throw Error(ErrorKind::kInvalidArgument, "add benchmark figure", figure.name,
                "its baseline '" + figure.baseline + "' was not added first");
  }
  Figure ratio{figure.name + " / " + base->name, base->value != 0.0 ? figure.value / base->value : 0.0, "x", "",
               "ratio to the baseline measured in the same run"};
  figures_.push_back(std::move(figure));
  figures_.push_back(std::move(ratio));
}

nlohmann::json BenchReport::to_json() const {
  nlohmann::json figures = nlohmann::json::array();
  for (const Figure& f : figures_) {
    nlohmann::json entry = {{"name", f.name}, {"value", f.value}, {"unit", f.unit}};
    if (!f.baseline.empty()) entry["baseline"] = f.baseline;
    if (!f.note.empty()) entry["note"] = f.note;
    figures.push_back(std::move(entry));
  }
  return {{"benchmark", name_},       {"description", description_}, {"measured_at", now_utc()},
          {"git_revision", git_revision()}, {"machine", machine_description()}, {"parameters", parameters_},
          {"figures", figures}};
}

void BenchReport::write(const fs::path& results_dir) const {
  fs::create_directories(results_dir);
  write_file_atomically(results_dir / (name_ + ".json"), to_json().dump(1) + "\n");
  write_results_table(results_dir);
}

nlohmann::json machine_description() {
  std::string cpu = "unknown";
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);) {
    if (line.rfind("model name", 0) == 0) {
      cpu = line.substr(line.find(':') + 2);
      break;
    }
  }
  double memory_gib = 0.0;
  std::ifstream meminfo("/proc/meminfo");
  for (std::string line; std::getline(meminfo, line);) {
    if (line.rfind("MemTotal:", 0) == 0) {
      memory_gib = std::stod(line.substr(9)) / (1024.0 * 1024.0);
      break;
    }
  }
  utsname uts{};
  ::uname(&uts);
  return {{"cpu", cpu},
          {"cores", std::thread::hardware_concurrency()},
          {"memory_gib", std::round(memory_gib * 10.0) / 10.0},
          {"kernel", std::string(uts.sysname) + " " + uts.release}};
}

std::string git_revision() {
  const std::string dir = SKINMAP_SOURCE_DIR;
  std::string revision = run_and_capture("git -C '" + dir + "' rev-parse --short HEAD 2>/dev/null");
  if (revision.empty()) return "unknown";
  if (!run_and_capture("git -C '" + dir + "' status --porcelain --untracked-files=no 2>/dev/null").empty()) {
    revision += "-dirty";
  }
  return revision;
}

void write_results_table(const fs::path& results_dir) {
  std::vector<nlohmann::json> reports;
  for (const auto& entry : fs::directory_iterator(results_dir)) {
    if (entry.path().extension() != ".json") continue;
    try {
      std::ifstream in(entry.path());
      nlohmann::json report = nlohmann::json::parse(in);
      // Other tools' results (the feature study) live beside the benchmarks' reports.
      if (report.is_object() && report.contains("benchmark") && report.contains("figures")) {
        reports.push_back(std::move(report));
      }
    } catch (const std::exception&) {
      continue;  // a foreign or half-written file does not break the table
    }
  }
  std::sort(reports.begin(), reports.end(),
            [](const auto& a, const auto& b) { return a.value("benchmark", "") < b.value("benchmark", ""); });
  std::ostringstream md;
  md << "# Benchmark results\n\n"
     << "Generated by the benchmarks in `bench/` (run `bench/run.sh`); do not edit by hand.\n"
     << "Each figure is compared with a baseline measured in the same run on the same machine.\n";
  for (const auto& r : reports) {
    const auto& m = r["machine"];
    md << "\n## " << r.value("benchmark", "?") << "\n\n"
       << r.value("description", "") << "\n\n"
       << "Measured " << r.value("measured_at", "?") << " at revision `" << r.value("git_revision", "?") << "` on "
       << m.value("cpu", "?") << " (" << m.value("cores", 0) << " cores, " << m.value("memory_gib", 0.0)
       << " GiB).";
    if (r.contains("parameters") && !r["parameters"].empty()) md << " Parameters: `" << r["parameters"].dump() << "`.";
    md << "\n\n| figure | value | unit | compared with |\n|---|---:|---|---|\n";
    for (const auto& f : r["figures"]) {
      md << "| " << f.value("name", "") << " | " << format_value(f.value("value", 0.0)) << " | "
         << f.value("unit", "") << " | " << f.value("baseline", "") << " |\n";
    }
  }
  write_file_atomically(results_dir / "README.md", md.str());
}

fs::path default_results_dir() {
  if (const char* from_env = std::getenv("SKINMAP_BENCH_RESULTS"); from_env != nullptr && *from_env != '\0') {
    return from_env;
  }
  return fs::path(SKINMAP_SOURCE_DIR) / "bench" / "results";
}

}  // namespace skinmap::bench
