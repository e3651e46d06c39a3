// A benchmark's results: named figures with units, next to the baseline they are
// compared with, plus the machine and the git revision they were measured on.
//
// write() saves bench/results/<name>.json and regenerates bench/results/README.md,
// the table the project README links to.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace skinmap::bench {

struct Figure {
  std::string name;       // "read tar.gz (100 frames)"
  double value = 0.0;
  std::string unit;       // "s", "frames/s", "MiB", "px"
  std::string baseline;   // name of the figure this one is compared with, or empty
  std::string note;       // what the figure means, when the name is not enough
};

class BenchReport {
 public:
  BenchReport(std::string name, std::string description);

  void add(Figure figure);
  // Adds a figure and its ratio to `baseline` (already added) as "<name> / <baseline>".
  void add_with_ratio(Figure figure);
  void set_parameter(const std::string& key, nlohmann::json value) { parameters_[key] = std::move(value); }

  nlohmann::json to_json() const;
  // Writes <results_dir>/<name>.json and regenerates <results_dir>/README.md.
  void write(const std::filesystem::path& results_dir) const;

  const std::vector<Figure>& figures() const { return figures_; }

 private:
  const Figure* find(const std::string& name) const;

  std::string name_;
  std::string description_;
  nlohmann::json parameters_ = nlohmann::json::object();
  std::vector<Figure> figures_;
};

// The machine: CPU model, cores, memory, kernel.
nlohmann::json machine_description();
// `git rev-parse --short HEAD` of the source tree, with "-dirty" when it has changes.
std::string git_revision();

// Regenerates README.md in `results_dir` from every *.json there.
void write_results_table(const std::filesystem::path& results_dir);

// bench/results in the source tree, or $SKINMAP_BENCH_RESULTS when set.
std::filesystem::path default_results_dir();

}  // namespace skinmap::bench
