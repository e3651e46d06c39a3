#include "engine/core/error.h"

namespace skinmap {
namespace {

std::string compose_message(const std::string& what, const std::string& where,
                            const std::string& why) {
  std::string message = "cannot " + what;
  if (!where.empty()) message += " (" + where + ")";
  if (!why.empty()) message += ": " + why;
  return message;
}

}  // namespace

const char* to_string(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::kInvalidArgument: return "invalid argument";
    case ErrorKind::kInvalidData: return "invalid data";
    case ErrorKind::kIo: return "i/o error";
    case ErrorKind::kLimitExceeded: return "limit exceeded";
    case ErrorKind::kCancelled: return "cancelled";
    case ErrorKind::kInternal: return "internal error";
  }
  return "error";
}

Error::Error(ErrorKind kind, std::string what, std::string where, std::string why)
    : std::runtime_error(compose_message(what, where, why)),
      kind_(kind),
      operation_(std::move(what)),
      location_(std::move(where)),
      reason_(std::move(why)) {}

void check_internal(bool condition, const char* what, const char* where) {
  if (!condition) throw Error(ErrorKind::kInternal, what, where, "an internal invariant failed");
}

}  // namespace skinmap
