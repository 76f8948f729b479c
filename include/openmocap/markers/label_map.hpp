#pragma once
// Label mapping: a take's marker labels (as the capture software wrote them)
// onto a layout's marker names. Handles subject prefixes ("Daniel:LFHD"),
// a small built-in table of vendor aliases (Plug-in Gait names of the same
// landmarks), unlabelled points ("*12", "C_1", "uname*3", empty), and a
// layout map file for everything else. See docs/FORMATS.md "## Real takes:
// label maps, exports, QA report".
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace omc {

/// "Subject:LFHD" -> "LFHD" (everything up to the last ':'), spaces trimmed.
std::string strip_subject_prefix(std::string_view label);

/// True for labels that name no marker: empty, "*N" (Vicon/HDM05 unnamed
/// trajectories), "C_N" (Cortex unidentified), "uname*N" (BTK default),
/// "Unlabeled N" / "Unlabelled N" (Motive), "Unidentified N" (QTM), "M*N".
bool is_unlabelled_point(std::string_view label);

/// One alias of the built-in table: `alias` is another vendor's name of the
/// landmark that `marker` names in our layouts.
struct LabelAlias {
  const char* alias;
  const char* marker;
  const char* why;
};
/// The built-in table (docs list it): Vicon Plug-in Gait names of cmu41
/// landmarks (LASI -> LFWT, RBAK -> RBAC, LTIB -> LSHN, ...) and the SFU
/// spelling LHEL -> LHEE.
const std::vector<LabelAlias>& builtin_label_aliases();

/// A layout map file (JSON): {"layout": "cmu41", "map": {"take label":
/// "layout marker", ...}, "ignore": ["take label", ...]}. Take labels match
/// the full label first, then the label without its subject prefix, then
/// case-insensitively.
struct LabelMapFile {
  std::string source;  ///< path, for errors
  std::string layout;
  std::vector<std::pair<std::string, std::string>> map;  ///< take label -> layout marker, file order
  std::vector<std::string> ignore;
};
/// Reads and validates a map file; throws omc::Error naming the file and the
/// key at fault (not an object, a value that is not a string, a take label
/// mapped twice).
LabelMapFile load_label_map(const std::filesystem::path& path);

struct LabelMapOptions {
  const LabelMapFile* file = nullptr;  ///< optional user map, applied first
  bool aliases = true;                 ///< use builtin_label_aliases()
  std::string source;                  ///< take path, for errors
};

/// Input labels -> layout markers.
struct LabelMap {
  std::vector<int> input_of_model;   ///< K: input index or -1 (missing)
  std::vector<std::string> missing;  ///< layout markers with no input label (occluded throughout)
  std::vector<std::string> extra;    ///< every input label not mapped (unknown + unlabelled + ignored), input order
  std::vector<std::string> unknown;  ///< named labels that are no layout marker
  std::vector<std::string> unlabelled;  ///< is_unlabelled_point() labels
  std::vector<std::string> ignored;     ///< listed under "ignore" of the map file
  /// K: how each marker was found: "exact", "prefix" (after stripping the
  /// subject), "case", "alias <name>", "map", or "" when missing.
  std::vector<std::string> how;
  int matched() const;
};

/// Per input label, in this order: the map file's ignore list, its map, the
/// name without subject prefix exactly, case-insensitively, the alias table.
/// Two input labels resolving to one marker are an error naming both (and
/// the marker), since one of them would be dropped silently otherwise.
LabelMap map_labels(const std::vector<std::string>& input_labels, const std::vector<std::string>& layout_names,
                    const LabelMapOptions& options = {});

/// How well `labels` fit one layout: the number of layout markers found.
struct LayoutFit {
  std::string layout;
  int matched = 0;
  int size = 0;
};
/// The shipped layouts (MarkerLayout::builtin_names()), best fit first
/// (most markers matched; ties by name).
std::vector<LayoutFit> fit_builtin_layouts(const std::vector<std::string>& labels);

}  // namespace omc
