// skinmap clinic add NAME [--data DIR]: a new clinic and its first API token, printed
// once on stdout; only the token's SHA-256 is stored.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <ctime>

#include "engine/core/error.h"
#include "storage/api_token.h"
#include "storage/embedded_store.h"
#include "tools/skinmap/command.h"
#include "tools/skinmap/terminal_progress.h"

namespace skinmap::cli {
namespace {

struct ClinicCommandOptions {
  std::string name;
  std::string data = "skinmap-data";
  std::string scopes = "read write";
  int expires_days = 0;
};

std::string utc_in_days(int days) {
  const std::time_t t = std::time(nullptr) + static_cast<std::time_t>(days) * 86400;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return text;
}

int run_clinic_add(const ClinicCommandOptions& options, const GlobalOptions& global) {
  if (options.name.empty() || options.name.size() > 200) {
    throw Error(ErrorKind::kInvalidArgument, "clinic add", "NAME", "must be 1 to 200 characters");
  }
  // "metrics" reads the server-wide counters, so it goes to an operator's token (e.g.
  // `clinic add ops --scopes metrics`), never by default to a clinic's staff.
  if (options.scopes != "read" && options.scopes != "read write" && options.scopes != "metrics" &&
      options.scopes != "read metrics" && options.scopes != "read write metrics") {
    throw Error(ErrorKind::kInvalidArgument, "clinic add", "--scopes",
                "must be \"read\", \"read write\", \"metrics\", \"read metrics\" or \"read write metrics\"");
  }
  storage::EmbeddedStore store = storage::open_embedded_store(options.data);
  for (const auto& m : store.applied_migrations()) {
    std::fprintf(stderr, "skinmap clinic: applied schema migration %d (%s)\n", m.version, m.name.c_str());
  }
  storage::Clinic clinic;
  try {
    clinic = store.storage->create_clinic(options.name);
  } catch (const storage::StorageError& e) {
    if (e.code() != storage::StorageError::Code::kConflict) throw;
    throw Error(ErrorKind::kInvalidArgument, "clinic add", options.name, "a clinic of this name already exists");
  }
  const std::string token = storage::generate_api_token();
  std::optional<std::string> expires;
  if (options.expires_days > 0) expires = utc_in_days(options.expires_days);
  store.storage->add_token(clinic.id, storage::hash_api_token(token), options.scopes, expires);
  if (global.json) {
    print_json_line({{"type", "result"}, {"command", "clinic add"}, {"clinic_id", clinic.id}, {"name", clinic.name},
                     {"token", token}, {"expires_at", expires ? nlohmann::json(*expires) : nlohmann::json(nullptr)}});
  } else {
    std::printf("%s\n", token.c_str());
  }
  return kExitOk;
}

}  // namespace

CommandRunner add_clinic_command(CLI::App& app, const GlobalOptions& global) {
  auto options = std::make_shared<ClinicCommandOptions>();
  CLI::App* cmd = app.add_subcommand("clinic", "Manage clinics of the platform");
  cmd->require_subcommand(1);
  CLI::App* add = cmd->add_subcommand("add", "Create a clinic and print one API token for it (shown once)");
  add->footer("The token is printed once on stdout; the database keeps only its SHA-256.");
  add->add_option("NAME", options->name, "Clinic name")->required();
  add->add_option("--data", options->data, "Data folder of skinmap serve")->capture_default_str();
  add->add_option("--scopes", options->scopes, "\"read write\", \"read\", \"metrics\" (server-wide /api/v1/metrics) or combinations")->capture_default_str();
  add->add_option("--expires-days", options->expires_days, "Token lifetime in days (0: no expiry)")
      ->check(CLI::Range(0, 3650))
      ->capture_default_str();
  return [options, &global] { return run_clinic_add(*options, global); };
}

}  // namespace skinmap::cli
