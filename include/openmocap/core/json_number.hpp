#pragma once
// Optional JSON numbers: metrics without a sample are null in the reports,
// NaN in the code and "n/a" in the printed summaries; these helpers are the
// one place that maps between the three.
#include <string>
#include <string_view>

#include "openmocap/core/json.hpp"

namespace omc {

/// object[key] as a double, or NaN when the key is missing, is not a number
/// or `object` is not an object (so a missing metric never throws).
double json_number_or_nan(const Json& object, std::string_view key);

/// Json(v) when v is finite, else null (JSON has no NaN or infinity).
Json json_number_or_null(double v);

/// v formatted with `format` (fmt syntax) when it is a number, else "n/a"
/// (null or missing metrics in printed tables and summaries).
std::string format_json_number(const Json& v, std::string_view format = "{:.2f}");

}  // namespace omc
