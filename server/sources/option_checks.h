#pragma once
// The wording of the sources' Options::Check() refusals, shared so that they all read alike.

#include <optional>
#include <sstream>
#include <string>

namespace rovdepth::sources {

// "field = value unit is outside [min, max] unit" (or "(min, max]" when the minimum is open);
// nullopt inside. NaN is outside.
template <class T>
std::optional<std::string> WhyOutside(const char* field, T value, T min, T max, const char* unit,
                                      bool min_open = false) {
  const bool above_min = min_open ? value > min : value >= min;
  if (above_min && value <= max) return std::nullopt;  // false for NaN
  std::ostringstream why;
  why << field << " = " << value << unit << " is outside " << (min_open ? "(" : "[") << min << ", "
      << max << "]" << unit;
  return why.str();
}

}  // namespace rovdepth::sources
