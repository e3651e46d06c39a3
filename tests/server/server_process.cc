#include "tests/server/server_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <thread>

#include "tests/support/temp_dir.h"
#include "tests/tools/run_command.h"

namespace skinmap::testing {

std::string skinmap_binary() {
  const char* from_env = std::getenv("SKINMAP_BINARY");
  return from_env != nullptr ? from_env : SKINMAP_BINARY_DEFAULT;
}

ServerProcess::ServerProcess(std::filesystem::path data_dir, std::vector<std::string> extra_args)
    : data_dir_(std::move(data_dir)) {
  std::filesystem::create_directories(data_dir_);
  err_path_ = data_dir_.string() + ".serve-" + std::to_string(::getpid()) + ".err";
  int out[2];
  if (::pipe(out) != 0) throw std::runtime_error("pipe failed");
  const std::string binary = skinmap_binary();
  std::vector<std::string> args = {binary, "serve", "--data", data_dir_.string(), "--port", "0"};
  args.insert(args.end(), extra_args.begin(), extra_args.end());
  pid_ = ::fork();
  if (pid_ < 0) throw std::runtime_error("fork failed");
  if (pid_ == 0) {
    ::dup2(out[1], STDOUT_FILENO);
    ::close(out[0]);
    ::close(out[1]);
    if (!std::freopen(err_path_.c_str(), "w", stderr) || !std::freopen("/dev/null", "r", stdin)) ::_exit(127);
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(binary.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(out[1]);
  std::string line;
  char c = 0;
  while (::read(out[0], &c, 1) == 1 && c != '\n') line.push_back(c);
  ::close(out[0]);
  const std::size_t colon = line.rfind(':');
  if (line.compare(0, 7, "http://") != 0 || colon == std::string::npos) {
    kill_hard();
    throw std::runtime_error("skinmap serve printed no URL: '" + line + "', stderr: " + stderr_text());
  }
  url_ = line;
  port_ = std::atoi(line.c_str() + colon + 1);
}

ServerProcess::~ServerProcess() {
  if (pid_ > 0) kill_hard();
}

int ServerProcess::terminate() {
  if (pid_ <= 0) return -1;
  ::kill(pid_, SIGTERM);
  int status = 0;
  ::waitpid(pid_, &status, 0);
  pid_ = -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

void ServerProcess::kill_hard() {
  if (pid_ <= 0) return;
  ::kill(pid_, SIGKILL);
  int status = 0;
  ::waitpid(pid_, &status, 0);
  pid_ = -1;
}

std::string ServerProcess::stderr_text() const {
  std::error_code ec;
  return std::filesystem::exists(err_path_, ec) ? read_text_file(err_path_) : "";
}

std::string add_clinic(const std::filesystem::path& data_dir, const std::string& name, const std::string& scopes) {
  const CommandResult r = run_skinmap({"clinic", "add", name, "--data", data_dir.string(), "--scopes", scopes});
  if (r.exit_code != 0) throw std::runtime_error("clinic add failed: " + r.err);
  std::string token = r.out;
  while (!token.empty() && (token.back() == '\n' || token.back() == '\r')) token.pop_back();
  return token;
}

}  // namespace skinmap::testing
