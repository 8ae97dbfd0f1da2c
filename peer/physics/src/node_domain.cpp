#include "membrane/physics/node_domain.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace membrane::physics {
namespace {

template <class Id>
std::vector<NodeDomain::Range> merge(std::span<const Id> ids) {
  std::vector<std::size_t> sorted(ids.begin(), ids.end());
  std::sort(sorted.begin(), sorted.end());
  sorted.erase(std::unique(sorted.begin(), sorted.end()), sorted.end());
  std::vector<NodeDomain::Range> ranges;
  for (const std::size_t id : sorted) {
    if (!ranges.empty() && ranges.back().end == id) {
      ++ranges.back().end;
    } else {
      ranges.push_back({id, id + 1});
    }
  }
  return ranges;
}

}  // namespace

NodeDomain::NodeDomain(std::vector<Range> ranges) : ranges_(std::move(ranges)) {
  for (const Range& r : ranges_) count_ += r.end - r.begin;
}

NodeDomain NodeDomain::all(std::size_t n) { return n == 0 ? NodeDomain() : NodeDomain({{0, n}}); }

NodeDomain NodeDomain::of(std::span<const std::uint32_t> ids) { return NodeDomain(merge(ids)); }
NodeDomain NodeDomain::of(std::span<const std::size_t> ids) { return NodeDomain(merge(ids)); }

bool NodeDomain::contains(std::size_t id) const {
  const auto after = std::upper_bound(ranges_.begin(), ranges_.end(), id, [](std::size_t i, const Range& r) { return i < r.begin; });
  return after != ranges_.begin() && id < std::prev(after)->end;
}

NodeDomain NodeDomain::complement(std::size_t n) const {
  if (!ranges_.empty() && ranges_.back().end > n) {
    throw std::invalid_argument("NodeDomain::complement: node " + std::to_string(ranges_.back().end - 1) + " is beyond " +
                                std::to_string(n) + " nodes");
  }
  std::vector<Range> out;
  std::size_t next = 0;
  for (const Range& r : ranges_) {
    if (r.begin > next) out.push_back({next, r.begin});
    next = r.end;
  }
  if (next < n) out.push_back({next, n});
  return NodeDomain(std::move(out));
}

std::vector<std::uint32_t> NodeDomain::ids() const {
  std::vector<std::uint32_t> out;
  out.reserve(count_);
  for (const Range& r : ranges_) {
    for (std::size_t i = r.begin; i < r.end; ++i) out.push_back(std::uint32_t(i));
  }
  return out;
}

}  // namespace membrane::physics
