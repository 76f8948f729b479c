#pragma once
// JSON files with errors that name the file and the byte where parsing
// failed, and typed field access that names the missing or wrong key.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

namespace omc {

using Json = nlohmann::json;

/// Parses a JSON (or .json.gz) file; throws omc::Error with file and byte.
Json load_json(const std::filesystem::path& path);
/// Writes pretty JSON atomically.
void save_json(const std::filesystem::path& path, const Json& value);

[[noreturn]] void throw_json_error(const std::string& file, const std::string& message);

/// Returns j[key] converted to T, or throws omc::Error naming `file`, the key
/// and the expected type ("context" describes where j sits, e.g. "bone Hips").
template <class T>
T json_get(const Json& j, const std::string& key, const std::string& file,
           const std::string& context = {}) {
  auto where = context.empty() ? std::string() : " in " + context;
  if (!j.is_object() || !j.contains(key))
    throw_json_error(file, "missing key '" + key + "'" + where);
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception& e) {
    throw_json_error(file, "key '" + key + "'" + where + " has the wrong type (" + e.what() + ")");
  }
}

}  // namespace omc
