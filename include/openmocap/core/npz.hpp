#pragma once
// .npy arrays and .npz archives (zip of .npy), as numpy writes and reads
// them: little-endian, C order, zip entries stored or deflated (zlib).
#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace omc {

/// One array: numpy dtype string ("<f4", "<f8", "<i4", "<i8", "|u1",
/// "|b1", "<U16" ...), shape, and the raw bytes in C order.
struct NpyArray {
  std::string dtype;
  std::vector<std::size_t> shape;
  std::string data;

  std::size_t size() const;          ///< number of elements
  std::size_t item_size() const;     ///< bytes per element
  /// Elements converted to double (numeric dtypes only, C order).
  std::vector<double> to_doubles() const;
  std::vector<float> to_floats() const;
  std::vector<std::int64_t> to_ints() const;
  /// Unicode (<U) or byte (|S) string elements, NUL padding removed.
  std::vector<std::string> to_strings() const;

  static NpyArray from_floats(std::vector<std::size_t> shape, const float* values);
  static NpyArray from_doubles(std::vector<std::size_t> shape, const double* values);
  static NpyArray from_int32(std::vector<std::size_t> shape, const std::int32_t* values);
  static NpyArray from_uint8(std::vector<std::size_t> shape, const std::uint8_t* values);
  /// A "<U{width}" array; width = longest string when 0.
  static NpyArray from_strings(std::vector<std::size_t> shape, const std::vector<std::string>& values,
                               std::size_t width = 0);
  /// A 0-d float32 scalar.
  static NpyArray scalar(float value);
};

/// Serialises one array as .npy (format version 1.0).
std::string encode_npy(const NpyArray& array);
/// Parses .npy bytes; `name` is used in errors.
NpyArray decode_npy(std::string_view bytes, const std::string& name);

using NpzArchive = std::map<std::string, NpyArray>;  ///< key (no ".npy") -> array

/// Reads an .npz file; throws omc::Error naming the file, entry and byte.
NpzArchive read_npz(const std::filesystem::path& path);
NpzArchive parse_npz(std::string_view bytes, const std::string& name);
/// Writes an .npz atomically; `compress` uses deflate (np.savez_compressed).
void write_npz(const std::filesystem::path& path, const NpzArchive& arrays, bool compress = true);
std::string encode_npz(const NpzArchive& arrays, bool compress = true);

}  // namespace omc
