// A list of problems found while checking input, each tied to where it was found.
//
// Validators collect every problem instead of stopping at the first, so a clinic can
// fix a bundle in one round trip. `location` is a JSON pointer ("/camera/K/0") or a
// path inside the bundle ("camera/000003.png").
#pragma once

#include <string>
#include <vector>

namespace skinmap {

struct Problem {
  std::string location;
  std::string message;

  // "location: message", the form the CLI prints one per line.
  std::string to_string() const;
};

class ProblemList {
 public:
  void add(std::string location, std::string message);
  void append(const ProblemList& other);

  bool empty() const { return problems_.empty(); }
  std::size_t size() const { return problems_.size(); }
  const std::vector<Problem>& items() const { return problems_; }
  auto begin() const { return problems_.begin(); }
  auto end() const { return problems_.end(); }

  // True when some problem's location starts with `prefix`.
  bool has_problem_at(const std::string& prefix) const;
  // All problems, one per line.
  std::string to_text() const;

 private:
  std::vector<Problem> problems_;
};

}  // namespace skinmap
