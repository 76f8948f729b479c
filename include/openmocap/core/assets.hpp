#pragma once
// Where the program's own small run-time files (assets/) and the shared
// data live.
#include <filesystem>

namespace omc {

/// assets/ of this checkout: $OPENMOCAP_ASSETS when set, else the
/// repository's assets/ folder compiled in at build time.
std::filesystem::path assets_dir();

/// The shared data folder: $OPENMOCAP_DATA when set, else ../shared/data
/// beside the repository. May not exist (the demo then uses built-ins).
std::filesystem::path shared_data_dir();

}  // namespace omc
