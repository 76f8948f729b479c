#pragma once
// Text helpers shared by the readers and writers: whole-token,
// locale-independent number parsing (no exceptions), ASCII case folding
// (file formats name things in ASCII; the C locale's tolower is not wanted
// for bytes >= 0x80), length units, and XML / HTML escaping.
#include <charconv>
#include <optional>
#include <string>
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

inline char ascii_lower(char c) { return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c; }
inline char ascii_upper(char c) { return (c >= 'a' && c <= 'z') ? static_cast<char>(c - 'a' + 'A') : c; }

inline std::string to_lower(std::string_view s) {
  std::string r(s);
  for (auto& c : r) c = ascii_lower(c);
  return r;
}
inline std::string to_upper(std::string_view s) {
  std::string r(s);
  for (auto& c : r) c = ascii_upper(c);
  return r;
}

/// ASCII case-insensitive equality.
inline bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i)
    if (ascii_lower(a[i]) != ascii_lower(b[i])) return false;
  return true;
}

/// Metres per unit for a length unit as files spell it (C3D POINT:UNITS,
/// TRC Units, CLI options): mm, cm, dm, m, in, any case, and the long forms
/// millimeters/millimetres, centimeters/centimetres, meters/metres,
/// inch/inches. Empty optional for anything else.
inline std::optional<double> parse_length_unit(std::string_view u) {
  if (iequals(u, "mm") || iequals(u, "millimeters") || iequals(u, "millimetres")) return 0.001;
  if (iequals(u, "cm") || iequals(u, "centimeters") || iequals(u, "centimetres")) return 0.01;
  if (iequals(u, "dm")) return 0.1;
  if (iequals(u, "m") || iequals(u, "meters") || iequals(u, "metres")) return 1.0;
  if (iequals(u, "in") || iequals(u, "inch") || iequals(u, "inches")) return 0.0254;
  return std::nullopt;
}

/// Text made safe for XML and HTML element content and attribute values
/// (either quote): & < > " ' become entities; "&#39;" rather than "&apos;",
/// which HTML 4 lacks. Other bytes, UTF-8 included, pass unchanged.
inline std::string xml_escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace omc
