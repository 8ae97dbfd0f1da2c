// nearestNode against a brute-force nearest search over every grid node in the plane.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>
#include <random>
#include <set>
#include <stdexcept>

#include "membrane/planner/nearest_node.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace {

using membrane::planner::nearestNode;
using membrane::protocol::DistinctId;
using membrane::protocol::FaceId;
using membrane::protocol::TetraGrid;

struct Point {
  double x, y;
};

Point plane(double r, double c) { return {c + r / 2, r * std::sqrt(3.0) / 2}; }

// The point in the plane of the grid of `level`, from its face's corners' plane positions.
Point pointOf(int level, FaceId face, std::array<double, 3> b) {
  const auto nodes = TetraGrid(level).faceNodes(face);
  Point p{0, 0};
  for (std::size_t i = 0; i < 3; ++i) {
    const Point q = plane(nodes[i].r, nodes[i].c);
    p.x += b[i] * q.x;
    p.y += b[i] * q.y;
  }
  return p;
}

// Distinct ids of the grid nodes nearest p (all of them, where several tie within 1e-9).
std::set<DistinctId> bruteNearest(const TetraGrid& grid, Point p, double scale) {
  double best = std::numeric_limits<double>::infinity();
  std::set<DistinctId> ids;
  for (int r = 0; r <= grid.n(); ++r) {
    for (int c = 0; c <= 2 * grid.n(); ++c) {
      const Point q = plane(r, c);
      const double d = std::hypot(q.x - p.x * scale, q.y - p.y * scale);
      if (d < best - 1e-9) {
        best = d;
        ids.clear();
      }
      if (d <= best + 1e-9) ids.insert(grid.distinctId({r, c}));
    }
  }
  return ids;
}

std::array<double, 3> randomWeights(std::mt19937& random) {
  std::uniform_real_distribution<double> u(0, 1);
  double a = u(random), b = u(random);
  if (a + b > 1) {
    a = 1 - a;
    b = 1 - b;
  }
  return {a, b, 1 - a - b};
}

TEST(NearestNode, AgreesWithBruteForceOnTheSameLevel) {
  std::mt19937 random(7);
  for (int level = 1; level <= 5; ++level) {
    const TetraGrid grid(level);
    for (int trial = 0; trial < 200; ++trial) {
      const FaceId face = FaceId(random() % grid.triangleCount());
      const auto b = randomWeights(random);
      const DistinctId got = nearestNode(grid, level, face, b);
      EXPECT_TRUE(bruteNearest(grid, pointOf(level, face, b), 1.0).count(got))
          << "level " << level << " face " << face << " weights " << b[0] << ", " << b[1];
    }
  }
}

TEST(NearestNode, AgreesWithBruteForceAcrossLevels) {
  std::mt19937 random(11);
  for (const auto& [from, to] : std::array<std::pair<int, int>, 6>{{{2, 5}, {3, 4}, {5, 2}, {6, 3}, {4, 4}, {1, 6}}}) {
    const TetraGrid grid(to);
    const TetraGrid source(from);
    for (int trial = 0; trial < 150; ++trial) {
      const FaceId face = FaceId(random() % source.triangleCount());
      const auto b = randomWeights(random);
      const DistinctId got = nearestNode(grid, from, face, b);
      EXPECT_TRUE(bruteNearest(grid, pointOf(from, face, b), std::ldexp(1.0, to - from)).count(got))
          << "from level " << from << " to " << to << " face " << face;
    }
  }
}

TEST(NearestNode, CornersLandOnTheirNodes) {
  // A corner of a coarse face is a node of every finer grid; a fine node on a coarse lattice
  // point stays there. Includes seam nodes, where the id comes through the fold.
  for (int from = 1; from <= 4; ++from) {
    const TetraGrid source(from);
    for (int to = from; to <= 6; ++to) {
      const TetraGrid grid(to);
      const int s = 1 << (to - from);
      for (FaceId f = 0; f < source.triangleCount(); f += 3) {
        const auto nodes = source.faceNodes(f);
        for (std::size_t k = 0; k < 3; ++k) {
          std::array<double, 3> b{0, 0, 0};
          b[k] = 1;
          EXPECT_EQ(nearestNode(grid, from, f, b), grid.distinctId({nodes[k].r * s, nodes[k].c * s}));
        }
      }
    }
  }
}

TEST(NearestNode, RejectsBadInput) {
  const TetraGrid grid(4);
  EXPECT_THROW(nearestNode(grid, 0, 0, {1, 0, 0}), std::invalid_argument);
  EXPECT_THROW(nearestNode(grid, 12, 0, {1, 0, 0}), std::invalid_argument);
  EXPECT_THROW(nearestNode(grid, 3, 4 * 64, {1, 0, 0}), std::invalid_argument);
  EXPECT_THROW(nearestNode(grid, 3, 0, {-0.1, 0.6, 0.5}), std::invalid_argument);
  EXPECT_THROW(nearestNode(grid, 3, 0, {0.5, 0.6, 0}), std::invalid_argument);
  EXPECT_THROW(nearestNode(grid, 3, 0, {std::nan(""), 0.5, 0.5}), std::invalid_argument);
  EXPECT_THROW(nearestNode(grid, 3, 0, {std::numeric_limits<double>::infinity(), 0, 0}), std::invalid_argument);
  try {
    nearestNode(grid, 3, 300, {1, 0, 0});
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("face 300"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(nearestNode(grid, 3, 0, {1 + 1e-12, -1e-12, 0}));  // within kBarycentricTolerance
}

}  // namespace
