// geometry::subdivide() against an independent implementation: OpenMesh's modified butterfly
// (bench/reference), on the sphere and on a surface without its symmetries, levels 1 -> 2 up
// to 7 -> 8.
//
// Where the two must agree. OpenMesh applies Zorin's valence-3 rule on the 12 edges incident
// to a tetrahedron vertex and the regular 8-point mask on every other edge, with the stencil
// points found by walking the mesh's faces. Our CornerRule::Zorin does the same, so every
// node must agree to rounding. CornerRule::Paper differs on the 12 corner edges only: on any
// other edge both endpoints have valence 6, and the 8 lattice points of our mask (fold()ed
// onto the surface) are exactly the vertices OpenMesh walks to, even when some of them are
// tetrahedron vertices. The two triangles on either side of a lattice edge stay two distinct
// faces of the surface: fold() is a local isomorphism of the triangulation away from the
// cones, and at a cone it maps the lattice's 6 triangles around it 2 to 1 onto the 3 real
// ones, triangles j and j+3 together, never two neighbouring ones. So the butterfly's wings
// and the triangles beyond them are the real faces, and the masks agree. The test checks this
// claim separately on the nodes whose stencil touches a tetrahedron vertex without being a
// corner edge.

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <iostream>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/grid_field.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/protocol/tetra_grid.hpp"
#include "membrane/reference/openmesh_butterfly.hpp"

namespace membrane {
namespace {

using geometry::CornerRule;
using geometry::GridField;
using protocol::GridNode;
using protocol::kLatticeDirections;
using protocol::TetraGrid;

constexpr int kFirstLevel = 1;
constexpr int kLastLevel = 7;  // subdivided to 8
constexpr double kAgreement = 1e-12;

// The sphere stretched by (1, 0.6, 1.7) with a smooth bump pushed out along d: no symmetry of
// the tetrahedron or the sphere survives, so a mapping error cannot hide behind one.
GridField lumpySurface(int level) {
  GridField x = geometry::spherePositions(level);
  const std::array<double, 3> d{0.48, -0.6, 0.64};  // unit length
  const auto v = x.values();
  for (std::size_t i = 0; i < v.size(); i += 3) {
    const double dx = v[i] - d[0], dy = v[i + 1] - d[1], dz = v[i + 2] - d[2];
    const double bump = 0.25 * std::exp(-3.0 * (dx * dx + dy * dy + dz * dz));
    v[i] = 1.0 * v[i] + bump * d[0];
    v[i + 1] = 0.6 * v[i + 1] + bump * d[1];
    v[i + 2] = 1.7 * v[i + 2] + bump * d[2];
  }
  x.syncDuplicates();
  return x;
}

struct Surface {
  const char* name;
  GridField (*make)(int);
};
const std::array<Surface, 2> kSurfaces{{{"sphere", geometry::spherePositions}, {"lumpy", lumpySurface}}};

struct Deviation {
  double value = 0;
  GridNode node{};
};

// Largest |a - b| over the components of the nodes where select(node index) holds.
template <class Select>
Deviation maxDeviation(const GridField& a, const GridField& b, Select select) {
  Deviation d;
  const std::size_t k = std::size_t(a.components());
  for (std::size_t i = 0; i < a.grid().gridNodeCount(); ++i) {
    if (!select(i)) continue;
    for (std::size_t j = 0; j < k; ++j) {
      const double diff = std::abs(a.values()[i * k + j] - b.values()[i * k + j]);
      if (diff > d.value || std::isnan(diff)) d = {diff, a.grid().node(i)};
    }
  }
  return d;
}

std::string describe(const GridField& ours, const GridField& theirs, GridNode p) {
  const double* a = ours.at(p);
  const double* b = theirs.at(p);
  std::string s = "node (" + std::to_string(p.r) + ", " + std::to_string(p.c) + "): ours (";
  for (int j = 0; j < 3; ++j) s += std::to_string(a[j]) + (j < 2 ? ", " : ")");
  s += " OpenMesh (";
  for (int j = 0; j < 3; ++j) s += std::to_string(b[j]) + (j < 2 ? ", " : ")");
  return s;
}

// The fine nodes whose regular 8-point stencil (p, q, p+e_{k+-1}, p+e_{k+-2}, q+e_{k+-1})
// reaches a tetrahedron vertex, fold()ed on the coarse lattice.
std::vector<unsigned char> stencilTouchesVertex(int levelFrom) {
  const TetraGrid coarse(levelFrom);
  const TetraGrid fine(levelFrom + 1);
  std::set<protocol::DistinctId> vertices;
  for (const GridNode v : coarse.tetrahedronVertices()) vertices.insert(coarse.distinctId(v));
  auto dir = [](int k) { return kLatticeDirections[std::size_t(((k % 6) + 6) % 6)]; };
  std::vector<unsigned char> mask(fine.gridNodeCount(), 0);
  for (std::size_t i = 0; i < mask.size(); ++i) {
    const reference::CoarseSource s = reference::coarseSource(fine.node(i));
    if (s.isOldNode) continue;
    const GridNode e{s.q.r - s.p.r, s.q.c - s.p.c};
    int k = 0;
    while (!(kLatticeDirections[std::size_t(k)] == e)) ++k;
    const std::array<GridNode, 8> stencil{s.p,          s.q,          s.p + dir(k + 1), s.p + dir(k - 1),
                                          s.p + dir(k + 2), s.p + dir(k - 2), s.q + dir(k + 1), s.q + dir(k - 1)};
    for (const GridNode x : stencil) {
      if (vertices.count(coarse.distinctId(x)) != 0) mask[i] = 1;
    }
  }
  return mask;
}

TEST(ButterflyReference, CoarseSourceNamesTheEdgeWhoseMidpointTheNodeIs) {
  for (int level = kFirstLevel; level <= kLastLevel; ++level) {
    const TetraGrid coarse(level);
    const TetraGrid fine(level + 1);
    for (std::size_t i = 0; i < fine.gridNodeCount(); ++i) {
      const GridNode node = fine.node(i);
      const reference::CoarseSource s = reference::coarseSource(node);
      ASSERT_TRUE(coarse.contains(s.p) && coarse.contains(s.q));
      if (s.isOldNode) {
        EXPECT_EQ(GridNode({2 * s.p.r, 2 * s.p.c}), node);
        continue;
      }
      EXPECT_EQ(GridNode({s.p.r + s.q.r, s.p.c + s.q.c}), node);
      const GridNode e{s.q.r - s.p.r, s.q.c - s.p.c};
      EXPECT_TRUE(e == kLatticeDirections[0] || e == kLatticeDirections[1] || e == kLatticeDirections[2]);
    }
  }
}

TEST(ButterflyReference, CornerEdgeMidpointsAreTwelveDistinctNodes) {
  for (int level = kFirstLevel; level <= kLastLevel; ++level) {
    const TetraGrid fine(level + 1);
    const std::vector<unsigned char> mask = reference::cornerEdgeMidpoints(level);
    ASSERT_EQ(mask.size(), fine.gridNodeCount());
    std::set<protocol::DistinctId> distinct;
    for (std::size_t i = 0; i < mask.size(); ++i) {
      if (mask[i] != 0) distinct.insert(fine.distinctId(fine.node(i)));
    }
    EXPECT_EQ(distinct.size(), 12u) << "level " << level;
    // Duplicates of a masked node are masked too.
    for (const auto& [duplicate, canonical] : fine.duplicates()) EXPECT_EQ(mask[duplicate], mask[canonical]);
  }
  EXPECT_THROW(reference::cornerEdgeMidpoints(protocol::kMaxLevel), std::invalid_argument);
}

TEST(ButterflyReference, OpenMeshMeshHasTheGridsCounts) {
  for (int level = kFirstLevel; level <= kLastLevel; ++level) {
    const TetraGrid coarse(level);
    const TetraGrid fine(level + 1);
    reference::OpenMeshButterfly om(geometry::spherePositions(level));
    EXPECT_EQ(om.baseVertexCount(), coarse.distinctNodeCount());
    EXPECT_EQ(om.baseFaceCount(), coarse.triangleCount());
    EXPECT_FALSE(om.hasResult());
    EXPECT_EQ(om.resultVertexCount(), 0u);
    EXPECT_THROW(om.subdivideOnce(), std::logic_error);
    EXPECT_THROW((void)om.resultOnGrid(), std::logic_error);
    om.prepare();
    om.subdivideOnce();
    EXPECT_EQ(om.resultVertexCount(), fine.distinctNodeCount());
    EXPECT_EQ(om.resultFaceCount(), fine.triangleCount());
    EXPECT_THROW(om.subdivideOnce(), std::logic_error);  // needs a fresh copy
    const GridField result = om.resultOnGrid();
    EXPECT_EQ(result.level(), level + 1);
    EXPECT_EQ(result.maxDuplicateMismatch(), 0.0);
  }
  EXPECT_THROW(reference::OpenMeshButterfly(GridField(2, 1)), std::invalid_argument);
}

TEST(ButterflyReference, ZorinMatchesOpenMeshAtEveryNode) {
  for (const Surface& surface : kSurfaces) {
    for (int level = kFirstLevel; level <= kLastLevel; ++level) {
      const GridField in = surface.make(level);
      const GridField ours = geometry::subdivide(in, CornerRule::Zorin);
      const GridField theirs = reference::openMeshSubdivide(in);
      ASSERT_EQ(ours.level(), level + 1);
      const Deviation d = maxDeviation(ours, theirs, [](std::size_t) { return true; });
      EXPECT_LE(d.value, kAgreement) << surface.name << ", level " << level << " -> " << level + 1 << ", worst "
                                     << describe(ours, theirs, d.node);
      EXPECT_EQ(ours.maxDuplicateMismatch(), 0.0) << surface.name << ", level " << level;
      std::cout << "[ zorin    ] " << surface.name << " level " << level << " -> " << level + 1
                << ": max |ours - OpenMesh| = " << d.value << "\n";
    }
  }
}

TEST(ButterflyReference, PaperMatchesOpenMeshOffTheCornerEdges) {
  for (const Surface& surface : kSurfaces) {
    for (int level = kFirstLevel; level <= kLastLevel; ++level) {
      const GridField in = surface.make(level);
      const GridField ours = geometry::subdivide(in, CornerRule::Paper);
      const GridField theirs = reference::openMeshSubdivide(in);
      const std::vector<unsigned char> corner = reference::cornerEdgeMidpoints(level);
      const std::vector<unsigned char> touches = stencilTouchesVertex(level);

      const Deviation regular = maxDeviation(ours, theirs, [&](std::size_t i) { return corner[i] == 0; });
      EXPECT_LE(regular.value, kAgreement) << surface.name << ", level " << level << ", worst "
                                           << describe(ours, theirs, regular.node);
      // The claim of the header comment, on its own: stencils through a cone that are not
      // corner edges agree too. There are such nodes at every level.
      std::size_t touching = 0;
      for (std::size_t i = 0; i < corner.size(); ++i) touching += (corner[i] == 0 && touches[i] != 0) ? 1 : 0;
      EXPECT_GT(touching, 0u);
      const Deviation nearCone =
          maxDeviation(ours, theirs, [&](std::size_t i) { return corner[i] == 0 && touches[i] != 0; });
      EXPECT_LE(nearCone.value, kAgreement) << surface.name << ", level " << level << ", worst "
                                            << describe(ours, theirs, nearCone.node);

      const Deviation atCorners = maxDeviation(ours, theirs, [&](std::size_t i) { return corner[i] != 0; });
      EXPECT_GT(atCorners.value, 1e-6) << surface.name << ", level " << level
                                       << ": the paper's rule should differ from Zorin's at the corner edges";
      std::cout << "[ paper    ] " << surface.name << " level " << level << " -> " << level + 1
                << ": max deviation at corner-edge midpoints " << atCorners.value << " (at ("
                << atCorners.node.r << ", " << atCorners.node.c << ")), elsewhere " << regular.value
                << ", of which next to a cone " << nearCone.value << "\n";
      RecordProperty(std::string("paper_corner_deviation_") + surface.name + "_level_" + std::to_string(level),
                     std::to_string(atCorners.value));
    }
  }
}

TEST(ButterflyReference, OldNodesAreKeptBitForBit) {
  for (const CornerRule rule : {CornerRule::Zorin, CornerRule::Paper}) {
    for (const Surface& surface : kSurfaces) {
      for (int level = kFirstLevel; level <= kLastLevel; ++level) {
        const GridField in = surface.make(level);
        const GridField ours = geometry::subdivide(in, rule);
        const GridField theirs = reference::openMeshSubdivide(in);
        std::size_t changed = 0;
        std::size_t changedByOpenMesh = 0;
        for (std::size_t i = 0; i < in.grid().gridNodeCount(); ++i) {
          const GridNode p = in.grid().node(i);
          const GridNode fine{2 * p.r, 2 * p.c};
          if (std::memcmp(ours.at(fine), in.at(p), 3 * sizeof(double)) != 0) ++changed;
          if (std::memcmp(theirs.at(fine), in.at(p), 3 * sizeof(double)) != 0) ++changedByOpenMesh;
        }
        EXPECT_EQ(changed, 0u) << protocol::toString(rule) << ", " << surface.name << ", level " << level;
        EXPECT_EQ(changedByOpenMesh, 0u) << surface.name << ", level " << level;
      }
    }
  }
}

}  // namespace
}  // namespace membrane
