// The number format of the Markdown tables of sweep and study reports.
#ifndef DYNID_CORE_TABLE_NUMBER_H_
#define DYNID_CORE_TABLE_NUMBER_H_

#include <fmt/format.h>

#include <cmath>
#include <string>

namespace dynid {

// Four significant digits ("0.01235", "1.235e+04"); an en dash for a value that is not finite
// (a missing run, an undefined statistic), so table columns stay aligned.
inline std::string TableNumber(double v) {
  return std::isfinite(v) ? fmt::format("{:.4g}", v) : "–";
}

}  // namespace dynid

#endif  // DYNID_CORE_TABLE_NUMBER_H_
