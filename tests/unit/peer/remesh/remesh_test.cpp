// The whole re-meshing pipeline on procedural genus-0 inputs.
#include "membrane/remesh/remesh.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <unistd.h>
#include <cstdio>

#include "membrane/protocol/mgrid.hpp"
#include "membrane/remesh/shapes.hpp"
#include "membrane/remesh/surface_distance.hpp"

namespace membrane::remesh {

using namespace geometry;

namespace {

struct Input {
  const char* name;
  SurfaceMesh mesh;
};

TEST(Remesh, ErrorFallsAsTheLevelRises) {
  const std::vector<Input> inputs = {{"ellipsoid 10:1:1", ellipsoid(10, 1, 1, 5)},
                                     {"blob", starBlob(0.5, 5, 7)},
                                     {"bent tube", bentTube(64, 20)},
                                     {"uneven blob", uneven(starBlob(0.3, 4, 3), 0.3, 3)}};
  for (const auto& [name, mesh] : inputs) {
    double previous = INFINITY;
    for (int level = 3; level <= 6; ++level) {
      RemeshOptions options;
      options.level = level;
      const RemeshResult r = remesh(mesh, options);
      EXPECT_EQ(r.sphereMap.foldedTriangles, 0u);
      EXPECT_EQ(r.positions.maxDuplicateMismatch(), 0.0);
      const SurfaceDistance d = surfaceDistance(mesh, toSurfaceMesh(r.positions), 20000);
      std::printf("%-18s level %d: path %-10s hausdorff %.4f rms %.5f (relative to the diagonal), %.3f s\n", name, level,
                  std::string(toString(r.sphereMap.path)).c_str(), d.relativeHausdorff(), d.relativeRms(),
                  r.seconds.meshToSphere + r.seconds.domainToSphere + r.seconds.lookup);
      EXPECT_LT(d.relativeRms(), previous) << name << ", level " << level;
      if (level == 6) {
        EXPECT_LT(d.relativeHausdorff(), 0.01) << name;
      }
      previous = d.relativeRms();
    }
  }
}

TEST(Remesh, ResultReadsBackBitForBitFromItsMgridFile) {
  RemeshOptions options;
  options.level = 5;
  const RemeshResult r = remesh(bentTube(32, 12), options);
  const auto v = r.positions.values();
  const protocol::Mgrid grid{5, std::vector<double>(v.begin(), v.end())};
  const auto path = std::filesystem::temp_directory_path() / ("membrane-remesh-test-" + std::to_string(::getpid()) + ".mgrid");
  protocol::writeMgrid(path, grid);
  const protocol::Mgrid back = protocol::readMgrid(path);
  std::filesystem::remove(path);
  ASSERT_EQ(back.level, 5);
  ASSERT_EQ(back.positions.size(), grid.positions.size());
  EXPECT_EQ(std::memcmp(back.positions.data(), grid.positions.data(), grid.positions.size() * sizeof(double)), 0);
}

TEST(Remesh, RejectsBadInputAndLevels) {
  SurfaceMesh open = ellipsoid(1, 1, 1, 2);
  open.triangles.pop_back();
  RemeshOptions options;
  EXPECT_THROW(remesh(open, options), std::invalid_argument);
  options.level = 12;
  EXPECT_THROW(remesh(ellipsoid(1, 1, 1, 2), options), std::invalid_argument);
}

}  // namespace
}  // namespace membrane::remesh
