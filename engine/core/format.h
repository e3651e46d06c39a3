// Numbers as they appear in messages: six significant digits, locale-independent.
#pragma once

#include <string>

namespace skinmap {

std::string format_number(double value);

}  // namespace skinmap
