#pragma once
// Lookup (DESIGN.md, "Geometry pipeline"): for each grid node on the sphere, the spherical
// triangle of the parameterised input that contains it, and barycentric interpolation of the
// input's 3D positions there. This is the exact way, with a spatial index on the sphere; the
// paper's raster way lives in peer/render and has the same signature (LookupFunction).

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/geometry/surface.hpp"

namespace membrane::remesh {

/// Locates points of the unit sphere in a spherical triangulation without folds.
class SphericalTriangleIndex {
 public:
  SphericalTriangleIndex(const std::vector<geometry::Vec3>& onSphere, const std::vector<protocol::Triangle>& triangles);
  ~SphericalTriangleIndex();
  SphericalTriangleIndex(SphericalTriangleIndex&&) noexcept;
  SphericalTriangleIndex& operator=(SphericalTriangleIndex&&) noexcept;

  struct Hit {
    std::uint32_t triangle = 0;
    std::array<double, 3> barycentric{};  // of the planar triangle through the three vertices, along the ray
  };
  /// The triangle containing direction p (need not be unit length); nullopt only if p is 0
  /// or not finite.
  std::optional<Hit> locate(const geometry::Vec3& p) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// input: the mesh with its 3D positions; onSphere: its vertices mapped to the sphere;
/// gridOnSphere: the domain's grid nodes on the sphere. Returns the grid's 3D positions.
using LookupFunction =
    std::function<geometry::GridField(const geometry::SurfaceMesh& input, const std::vector<geometry::Vec3>& onSphere, const geometry::GridField& gridOnSphere)>;

geometry::GridField lookupExact(const geometry::SurfaceMesh& input, const std::vector<geometry::Vec3>& onSphere, const geometry::GridField& gridOnSphere);

}  // namespace membrane::remesh
