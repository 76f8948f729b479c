#include "openmocap/core/json.hpp"

#include "openmocap/core/error.hpp"
#include "openmocap/core/file.hpp"

namespace omc {

void throw_json_error(const std::string& file, const std::string& message) {
  throw Error::in_file(file, message);
}

Json load_json(const std::filesystem::path& path) {
  const std::string text = read_file(path);
  try {
    return Json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    // e.byte is 1-based position of the failing character.
    std::int64_t byte = e.byte > 0 ? static_cast<std::int64_t>(e.byte) - 1 : 0;
    std::int64_t line = 1;
    for (std::int64_t i = 0; i < byte && i < static_cast<std::int64_t>(text.size()); ++i)
      line += text[i] == '\n';
    throw Error::at_line(path.string(), line,
                         "malformed JSON (byte " + std::to_string(byte) + "): " + e.what());
  }
}

void save_json(const std::filesystem::path& path, const Json& value) {
  write_file_atomic(path, value.dump(2) + "\n");
}

}  // namespace omc
