#include "openmocap/core/json_number.hpp"

#include <fmt/format.h>

#include <cmath>
#include <limits>

namespace omc {

double json_number_or_nan(const Json& object, std::string_view key) {
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  if (!object.is_object()) return nan;
  const auto it = object.find(key);
  return it != object.end() && it->is_number() ? it->get<double>() : nan;
}

Json json_number_or_null(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

std::string format_json_number(const Json& v, std::string_view format) {
  return v.is_number() ? fmt::format(fmt::runtime(format), v.get<double>()) : std::string("n/a");
}

}  // namespace omc
