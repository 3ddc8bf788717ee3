// The text of a number that reads back as exactly that number, for canonical strings
// (fingerprints), error messages and YAML written back (tuned gains).
#pragma once

#include <cstdio>
#include <string>

namespace csc::config {

/// v with 17 significant digits ("%.17g"): parsing the text gives v again, bit for bit.
inline std::string g17(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

}  // namespace csc::config
