#pragma once
// One error type for every bad input: it names the file, the place in it
// (a 1-based line, or a 0-based byte offset) and what was expected, so that
// the CLI can print a single clear line and exit 1.
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

namespace omc {

class Error : public std::runtime_error {
 public:
  /// Error without a file (bad option, internal precondition).
  explicit Error(std::string message);
  /// Error about a whole file (missing, unreadable, wrong kind).
  static Error in_file(std::string file, std::string message);
  /// Error at a 1-based line of a text file.
  static Error at_line(std::string file, std::int64_t line, std::string message);
  /// Error at a 0-based byte offset of a binary file.
  static Error at_offset(std::string file, std::int64_t offset, std::string message);

  const std::string& file() const { return file_; }
  std::optional<std::int64_t> line() const { return line_; }
  std::optional<std::int64_t> offset() const { return offset_; }
  /// The message without the location prefix.
  const std::string& message() const { return message_; }

 private:
  Error(std::string file, std::optional<std::int64_t> line, std::optional<std::int64_t> offset,
        std::string message);
  std::string file_;
  std::optional<std::int64_t> line_;
  std::optional<std::int64_t> offset_;
  std::string message_;
};

}  // namespace omc
