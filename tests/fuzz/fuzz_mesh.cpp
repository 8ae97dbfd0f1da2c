// libFuzzer target: the checks every imported mesh passes (remesh::removeDegenerateTriangles,
// then remesh::closedGenusZeroFault), on meshes made from the bytes. The file readers
// themselves are assimp's: in this process its known crashes (a binary PLY cut short) would
// stop the run at once, and importMesh runs them in a child process anyway (import_test's
// hostile files); what is ours is what happens to the mesh they return.
//
// An input: byte 0 the vertex count n (1 .. 256); then n vertices of 3 signed bytes each (a
// coarse lattice, so that coincident vertices, slivers and zero-area triangles are common),
// or, where byte 1 is odd, of 3 floats (NaN and infinities included); then triangles of 3
// bytes each, indices taken modulo n + 2 (so that some point past the vertices).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

#include "membrane/geometry/surface.hpp"
#include "membrane/remesh/import.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const std::size_t n = std::size_t(data[0]) + 1;
  const bool floats = (data[1] & 1) != 0;
  std::size_t at = 2;
  membrane::geometry::SurfaceMesh mesh;
  for (std::size_t v = 0; v < n; ++v) {
    membrane::geometry::Vec3 p{};
    for (int k = 0; k < 3; ++k) {
      if (floats) {
        if (at + 4 > size) return 0;
        float f;
        std::memcpy(&f, data + at, 4);
        at += 4;
        p[std::size_t(k)] = double(f);
      } else {
        if (at + 1 > size) return 0;
        p[std::size_t(k)] = double(std::int8_t(data[at++]));
      }
    }
    mesh.vertices.push_back(p);
  }
  for (; at + 3 <= size; at += 3) {
    mesh.triangles.push_back({std::uint32_t(data[at] % (n + 2)), std::uint32_t(data[at + 1] % (n + 2)), std::uint32_t(data[at + 2] % (n + 2))});
  }
  const std::size_t before = mesh.triangles.size();
  const std::size_t removed = membrane::remesh::removeDegenerateTriangles(mesh);
  if (removed > before || mesh.triangles.size() != before - removed) std::abort();
  // Compaction renumbers what it keeps and marks an index past the vertices as no vertex
  // (UINT32_MAX), for the validation to name; it makes none up.
  for (const auto& t : mesh.triangles)
    for (const auto v : t)
      if (v >= mesh.vertices.size() && v != UINT32_MAX) std::abort();
  const auto fault = membrane::remesh::closedGenusZeroFault(mesh);
  if (fault && (fault->empty() || fault->find('\n') != std::string::npos)) std::abort();  // one line, always
  return 0;
}
