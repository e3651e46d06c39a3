// Runs the skinmap executable with arguments and captures its exit code and output.
#pragma once

#include <string>
#include <vector>

namespace skinmap::testing {

struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

// Runs `skinmap ARGS...` (the binary of this build) with no terminal attached.
CommandResult run_skinmap(const std::vector<std::string>& args);

}  // namespace skinmap::testing
