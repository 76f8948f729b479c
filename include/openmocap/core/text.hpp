#pragma once
// Number parsing shared by the text readers (BVH, ASF/AMC, SFU, OBJ):
// whole-token, locale-independent, no exceptions.
#include <charconv>
#include <string_view>

namespace omc {

/// Parses the whole token as a double; a leading '+' is accepted. False on
/// an empty token, trailing characters or overflow (NaN/inf spelled out
/// are parsed; callers reject non-finite values where they must).
inline bool parse_double(std::string_view token, double& value) {
  const char* b = token.data();
  const char* e = b + token.size();
  if (b != e && *b == '+') ++b;
  if (b == e) return false;
  auto r = std::from_chars(b, e, value);
  return r.ec == std::errc() && r.ptr == e;
}

}  // namespace omc
