#include "openmocap/skeleton/skeleton.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "openmocap/core/error.hpp"

namespace omc {

int Skeleton::add_joint(std::string name, int parent, const Vec3& offset) {
  const int index = size();
  if (parent >= index || parent < -1)
    throw Error(fmt::format("joint '{}': parent {} must be an earlier joint", name, parent));
  if (parent == -1 && index != 0) throw Error(fmt::format("joint '{}': only the first joint may be the root", name));
  if (find(name)) throw Error(fmt::format("joint name '{}' is used twice", name));
  names_.push_back(std::move(name));
  parents_.push_back(parent);
  offsets_.push_back(offset);
  end_sites_.emplace_back();
  return index;
}

void Skeleton::set_end_site(int j, const Vec3& offset) { end_sites_.at(j) = offset; }
void Skeleton::set_offset(int j, const Vec3& offset) { offsets_.at(j) = offset; }
void Skeleton::set_name(int j, std::string name) { names_.at(j) = std::move(name); }

std::vector<int> Skeleton::children(int j) const {
  std::vector<int> c;
  for (int i = j + 1; i < size(); ++i)
    if (parents_[i] == j) c.push_back(i);
  return c;
}

std::optional<int> Skeleton::find(std::string_view name) const {
  for (int i = 0; i < size(); ++i)
    if (names_[i] == name) return i;
  return std::nullopt;
}

int Skeleton::index_of(std::string_view name) const {
  if (auto i = find(name)) return *i;
  throw Error(fmt::format("unknown joint '{}'; the skeleton has: {}", name, fmt::join(names_, " ")));
}

std::vector<Vec3> Skeleton::rest_positions() const {
  std::vector<Vec3> p(size());
  for (int j = 0; j < size(); ++j) p[j] = parents_[j] < 0 ? offsets_[j] : Vec3(p[parents_[j]] + offsets_[j]);
  if (!p.empty()) {
    Vec3 root = p[0];
    for (auto& x : p) x -= root;
  }
  return p;
}

}  // namespace omc
