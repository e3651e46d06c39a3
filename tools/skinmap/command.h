// What every subcommand shares: output mode and exit codes (shared/spec/cli.md).
#pragma once

#include <functional>
#include <memory>

namespace CLI {
class App;
}

namespace skinmap::cli {

enum ExitCode : int { kExitOk = 0, kExitFailure = 1, kExitUsage = 2 };

struct GlobalOptions {
  bool json = false;   // progress and the result as JSON lines on stdout
  bool quiet = false;  // no progress bar even on a terminal
};

// A registered subcommand: `run` is called after parsing and returns the exit code.
using CommandRunner = std::function<int()>;

// Each subcommand's file provides one of these; it adds options to `app` and returns
// the function to run.
CommandRunner add_validate_command(CLI::App& app, const GlobalOptions& global);
CommandRunner add_simulate_command(CLI::App& app, const GlobalOptions& global);
CommandRunner add_calibrate_command(CLI::App& app, const GlobalOptions& global);
CommandRunner add_reconstruct_command(CLI::App& app, const GlobalOptions& global);
CommandRunner add_features_command(CLI::App& app, const GlobalOptions& global);
CommandRunner add_compound_command(CLI::App& app, const GlobalOptions& global);
CommandRunner add_reslice_command(CLI::App& app, const GlobalOptions& global);
CommandRunner add_relocalize_command(CLI::App& app, const GlobalOptions& global);
CommandRunner add_serve_command(CLI::App& app, const GlobalOptions& global);
CommandRunner add_clinic_command(CLI::App& app, const GlobalOptions& global);

}  // namespace skinmap::cli
