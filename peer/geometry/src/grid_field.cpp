#include "membrane/geometry/grid_field.hpp"

#include <algorithm>
#include <bit>
#include <cstdint>
#include <limits>
#include <cmath>
#include <stdexcept>
#include <string>

namespace membrane::geometry {

GridField::GridField(int level, int components) : grid_(level), components_(components) {
  if (components < 1 || components > 4) {
    throw std::invalid_argument("a grid field has 1 to 4 components per node, not " + std::to_string(components));
  }
  values_.assign(grid_.gridNodeCount() * std::size_t(components), 0.0);
}

void GridField::syncDuplicates() {
  const std::size_t k = std::size_t(components_);
  for (const auto& [duplicate, canonical] : grid_.duplicates()) {
    std::copy_n(values_.data() + canonical * k, k, values_.data() + duplicate * k);
  }
}

double GridField::maxDuplicateMismatch() const {
  const std::size_t k = std::size_t(components_);
  double worst = 0;
  for (const auto& [duplicate, canonical] : grid_.duplicates()) {
    for (std::size_t i = 0; i < k; ++i) {
      const double a = values_[duplicate * k + i];
      const double b = values_[canonical * k + i];
      if (std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b)) continue;
      // Any difference in the bits counts, even -0 against +0 or two different NaNs.
      const double d = std::abs(a - b);
      worst = std::max(worst, std::isnan(d) ? INFINITY : std::max(d, std::numeric_limits<double>::denorm_min()));
    }
  }
  return worst;
}

}  // namespace membrane::geometry

namespace membrane::geometry {

GridField restrictTo(const GridField& fine, int level) {
  if (level < protocol::kMinLevel || level > fine.level()) {
    throw std::invalid_argument("restrictTo: level " + std::to_string(level) + " is not between " +
                                std::to_string(protocol::kMinLevel) + " and the field's level " + std::to_string(fine.level()));
  }
  GridField coarse(level, fine.components());
  const int step = 1 << (fine.level() - level);
  const auto& grid = coarse.grid();
  for (int r = 0; r <= grid.n(); ++r) {
    for (int c = 0; c <= 2 * grid.n(); ++c) {
      std::copy_n(fine.at(protocol::GridNode{r * step, c * step}), fine.components(), coarse.at(protocol::GridNode{r, c}));
    }
  }
  return coarse;
}

}  // namespace membrane::geometry
