#include "engine/core/problems.h"

namespace skinmap {

std::string Problem::to_string() const {
  return location.empty() ? message : location + ": " + message;
}

void ProblemList::add(std::string location, std::string message) {
  problems_.push_back(Problem{std::move(location), std::move(message)});
}

void ProblemList::append(const ProblemList& other) {
  problems_.insert(problems_.end(), other.problems_.begin(), other.problems_.end());
}

bool ProblemList::has_problem_at(const std::string& prefix) const {
  for (const auto& p : problems_) {
    if (p.location.compare(0, prefix.size(), prefix) == 0) return true;
  }
  return false;
}

std::string ProblemList::to_text() const {
  std::string text;
  for (const auto& p : problems_) text += p.to_string() + "\n";
  return text;
}

}  // namespace skinmap
