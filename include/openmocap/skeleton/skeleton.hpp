#pragma once
// A joint hierarchy with rest offsets. Rest orientation of every joint is
// the identity (the BVH model): a joint's offset is expressed in its
// parent's frame, which at rest is aligned with the world. Immutable once
// built and shared between threads.
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "openmocap/core/types.hpp"

namespace omc {

class Skeleton {
 public:
  /// Appends a joint; `parent` must be -1 (root, only the first joint) or an
  /// earlier index, so that index order is a valid evaluation order.
  int add_joint(std::string name, int parent, const Vec3& offset);
  /// Offset of the leaf "End Site" below joint j (BVH), when it has one.
  void set_end_site(int j, const Vec3& offset);
  void set_offset(int j, const Vec3& offset);
  void set_name(int j, std::string name);

  int size() const { return static_cast<int>(names_.size()); }
  const std::string& name(int j) const { return names_[j]; }
  int parent(int j) const { return parents_[j]; }
  const Vec3& offset(int j) const { return offsets_[j]; }
  const std::vector<std::string>& names() const { return names_; }
  const std::vector<int>& parents() const { return parents_; }
  bool has_end_site(int j) const { return end_sites_[j].has_value(); }
  const Vec3& end_site(int j) const { return *end_sites_[j]; }
  std::vector<int> children(int j) const;

  /// Index of the joint with exactly this name.
  std::optional<int> find(std::string_view name) const;
  /// Like find(), but throws omc::Error listing the known names.
  int index_of(std::string_view name) const;

  /// World positions of the joints in the rest pose with the root at origin.
  std::vector<Vec3> rest_positions() const;

 private:
  std::vector<std::string> names_;
  std::vector<int> parents_;
  std::vector<Vec3> offsets_;
  std::vector<std::optional<Vec3>> end_sites_;
};

}  // namespace omc
