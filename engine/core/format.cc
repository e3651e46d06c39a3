#include "engine/core/format.h"

#include <cstdio>

namespace skinmap {

std::string format_number(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

}  // namespace skinmap
