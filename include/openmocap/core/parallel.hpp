#pragma once
// Parallel loops over independent items (sequences, frame blocks). On these
// 2-core machines parallelise over whole work items, not inside a frame
// (ARCHITECTURE.md, measured facts).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstdint>

namespace omc {

/// Calls fn(begin, end) on disjoint sub-ranges of [0, n) in parallel; each
/// call should reuse its own workspace for its whole range.
template <class Fn>
void parallel_for_blocks(std::int64_t n, std::int64_t grain, Fn&& fn) {
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, n, grain > 0 ? grain : 1),
                    [&](const tbb::blocked_range<std::int64_t>& r) { fn(r.begin(), r.end()); });
}

}  // namespace omc
