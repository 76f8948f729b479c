#pragma once
// Whole-file reading and atomic writing. Files ending in .gz are
// decompressed transparently (the MakeHuman assets ship gzipped).
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace omc {

/// Reads a whole file as bytes; `.gz` files are inflated. Throws omc::Error
/// naming the file when it is missing, unreadable or a corrupt gzip stream.
std::string read_file(const std::filesystem::path& path);

/// Writes `bytes` to `path` atomically (temporary file in the same folder,
/// then rename), so a crash never leaves a half-written output.
void write_file_atomic(const std::filesystem::path& path, std::string_view bytes);

/// Splits text into lines (handles \n and \r\n); the line index + 1 is the
/// 1-based line number used in errors.
std::vector<std::string_view> split_lines(std::string_view text);

}  // namespace omc
