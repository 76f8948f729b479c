#pragma once
// Row labels of a markdown table in a comparison fragment (tests only).
#include <string>
#include <vector>

#include "openmocap/core/file.hpp"

namespace omc::test {

/// Labels (first cell) of the rows of the first table after `title`.
inline std::vector<std::string> table_rows_after(const std::string& md, const std::string& title) {
  std::vector<std::string> rows;
  const auto at = md.find(title);
  if (at == std::string::npos) return rows;
  bool in_table = false;
  for (const auto line : split_lines(md.substr(at))) {
    const std::string l(line);
    if (l.rfind("| method", 0) == 0 || l.rfind("|---", 0) == 0) {
      in_table = true;
      continue;
    }
    if (in_table && l.rfind("| ", 0) != 0) break;
    if (in_table) rows.push_back(l.substr(2, l.find(" |", 2) - 2));
  }
  return rows;
}

}  // namespace omc::test
