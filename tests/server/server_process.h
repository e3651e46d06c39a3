// Runs `skinmap serve --data DIR --port 0` as a child process, reads the URL it prints,
// and stops it with SIGTERM or SIGKILL, as an operator or a crash would.
#pragma once

#include <sys/types.h>

#include <filesystem>
#include <string>
#include <vector>

namespace skinmap::testing {

std::string skinmap_binary();

class ServerProcess {
 public:
  explicit ServerProcess(std::filesystem::path data_dir, std::vector<std::string> extra_args = {});
  ~ServerProcess();  // SIGKILL if still running
  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  int port() const { return port_; }
  const std::string& url() const { return url_; }
  pid_t pid() const { return pid_; }

  // SIGTERM and wait; returns the exit code (128 + signal when killed by one).
  int terminate();
  void kill_hard();  // SIGKILL and wait
  std::string stderr_text() const;

 private:
  std::filesystem::path data_dir_;
  std::filesystem::path err_path_;
  pid_t pid_ = -1;
  int port_ = 0;
  std::string url_;
};

// `skinmap clinic add NAME --data DIR`: the token it prints.
std::string add_clinic(const std::filesystem::path& data_dir, const std::string& name,
                       const std::string& scopes = "read write");

}  // namespace skinmap::testing
