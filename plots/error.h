#pragma once
// One exception type for everything plots/ refuses to do: a missing font, an
// unusable GL backend, a bad GALLIUM_DRIVER, an unwritable PNG. The message
// always says what was wrong and what to do about it.

#include <stdexcept>
#include <string>

namespace imr::plots {

class PlotError : public std::runtime_error {
 public:
  explicit PlotError(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace imr::plots
