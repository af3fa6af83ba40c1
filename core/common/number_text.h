// Command-line values that read as numbers but are not finite ("nan", "inf", "-1e999"): range
// checks let NaN through (every comparison with it is false), so the tools refuse these first.
#pragma once

#include <cmath>
#include <cstdlib>
#include <string>

namespace deform {

/// Whether all of `text` reads as a floating-point number (NaN and infinities included), into
/// `*value`.
inline bool read_number(const std::string& text, double* value) {
  char* end = nullptr;
  *value = std::strtod(text.c_str(), &end);
  return end != text.c_str() && *end == '\0';
}

/// "a finite number is needed, not 'nan'" when `text` reads as a number that is NaN or
/// infinite; "" for finite numbers and for text that is no number (left to the option's own
/// conversion and its message). The shape of a CLI11 validator's answer.
inline std::string non_finite_number_error(const std::string& text) {
  double v = 0;
  if (!read_number(text, &v) || std::isfinite(v)) return "";
  return "a finite number is needed, not '" + text + "'";
}

}  // namespace deform
