// Command-line values that read as numbers but are not finite ("nan", "inf", "-1e999"): range
// checks let NaN through (every comparison with it is false), so the tools refuse these first.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>

namespace deform {

/// "a finite number is needed, not 'nan'" when all of `text` reads as a floating-point number
/// that is NaN or infinite; "" for finite numbers and for text that is no number (left to the
/// option's own conversion and its message). The shape of a CLI11 validator's answer.
inline std::string non_finite_number_error(const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end == text.c_str() || *end != '\0' || std::isfinite(v)) return "";
  return "a finite number is needed, not '" + text + "'";
}

}  // namespace deform
