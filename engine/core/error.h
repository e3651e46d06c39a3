// Errors that carry what failed, where, and why.
//
// Error policy (engine): broken preconditions and unreadable input throw skinmap::Error;
// algorithmic outcomes (a frame that could not be tracked) are returned as data.
// Thread-safe: Error is an immutable value.
#pragma once

#include <stdexcept>
#include <string>

namespace skinmap {

enum class ErrorKind {
  kInvalidArgument,  // a caller passed something that breaks a documented precondition
  kInvalidData,      // input data (a bundle, a file) does not follow its format
  kIo,               // the file system or a stream failed
  kLimitExceeded,    // input is larger than a configured safety limit
  kCancelled,        // the user or a caller asked to stop
  kInternal,         // a bug: an invariant of our own code did not hold
};

const char* to_string(ErrorKind kind);

class Error : public std::runtime_error {
 public:
  // what: the operation or object that failed ("read session.json");
  // where: the file, JSON path or parameter concerned ("bundle.tar/session.json");
  // why: the reason, phrased so that the user knows what to change.
  Error(ErrorKind kind, std::string what, std::string where, std::string why);

  ErrorKind kind() const { return kind_; }
  const std::string& operation() const { return operation_; }
  const std::string& location() const { return location_; }
  const std::string& reason() const { return reason_; }

 private:
  ErrorKind kind_;
  std::string operation_;
  std::string location_;
  std::string reason_;
};

// Throws kInternal when an invariant of our own code is broken.
void check_internal(bool condition, const char* what, const char* where);

}  // namespace skinmap
