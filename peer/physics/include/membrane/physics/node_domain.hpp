#pragma once
// The distinct nodes a peer integrates (DESIGN.md, "Tiles, partitions, packets"): the nodes of
// the tiles it owns plus the ghost rings its method needs, as sorted, disjoint, non-adjacent
// half-open ranges of distinct ids. The sweep, the integrators' vector loops and their error
// norms run range by range; on one peer the domain is the whole surface, one range, and the
// loops are the ones they were (bench physics checks that this costs nothing).
//
// Distinct ids follow the grid's rows, so a tile of 8 x 8 cells is 8 or 9 runs of 8 or 9 ids
// and a peer's domain a few hundred ranges at level 8: the per-range overhead is a loop
// set-up, not a per-node test.

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace membrane::physics {

class NodeDomain {
 public:
  struct Range {
    std::size_t begin = 0, end = 0;  // [begin, end), begin < end
    friend bool operator==(const Range&, const Range&) = default;
  };

  /// No nodes. (A viewer's domain.)
  NodeDomain() = default;
  /// Every node of a surface of n distinct nodes: one range.
  static NodeDomain all(std::size_t n);
  /// The nodes listed (any order, repeats allowed), merged into ranges.
  static NodeDomain of(std::span<const std::uint32_t> ids);
  static NodeDomain of(std::span<const std::size_t> ids);

  std::span<const Range> ranges() const { return ranges_; }
  std::size_t count() const { return count_; }
  bool empty() const { return count_ == 0; }
  bool contains(std::size_t id) const;
  /// Whether this is every node of a surface of n nodes.
  bool isAll(std::size_t n) const { return count_ == n && (n == 0 || (ranges_.size() == 1 && ranges_[0].begin == 0)); }
  /// The nodes of 0..n-1 not in this domain (every id must be < n).
  NodeDomain complement(std::size_t n) const;
  /// Every id, increasing.
  std::vector<std::uint32_t> ids() const;

  /// Calls f(begin, end) for each range, in order.
  template <class F>
  void forEachRange(F&& f) const {
    for (const Range& r : ranges_) f(r.begin, r.end);
  }

  friend bool operator==(const NodeDomain&, const NodeDomain&) = default;

 private:
  explicit NodeDomain(std::vector<Range> ranges);
  std::vector<Range> ranges_;
  std::size_t count_ = 0;
};

}  // namespace membrane::physics
