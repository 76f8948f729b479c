#include "openmocap/core/error.hpp"

#include <fmt/format.h>

namespace omc {
namespace {
std::string format_what(const std::string& file, std::optional<std::int64_t> line,
                        std::optional<std::int64_t> offset, const std::string& message) {
  if (file.empty()) return message;
  if (line) return fmt::format("{}:{}: {}", file, *line, message);
  if (offset) return fmt::format("{}: at byte {}: {}", file, *offset, message);
  return fmt::format("{}: {}", file, message);
}
}  // namespace

Error::Error(std::string message) : Error({}, std::nullopt, std::nullopt, std::move(message)) {}

Error::Error(std::string file, std::optional<std::int64_t> line, std::optional<std::int64_t> offset,
             std::string message)
    : std::runtime_error(format_what(file, line, offset, message)),
      file_(std::move(file)),
      line_(line),
      offset_(offset),
      message_(std::move(message)) {}

Error Error::in_file(std::string file, std::string message) {
  return Error(std::move(file), std::nullopt, std::nullopt, std::move(message));
}
Error Error::at_line(std::string file, std::int64_t line, std::string message) {
  return Error(std::move(file), line, std::nullopt, std::move(message));
}
Error Error::at_offset(std::string file, std::int64_t offset, std::string message) {
  return Error(std::move(file), std::nullopt, offset, std::move(message));
}

}  // namespace omc
