#include "membrane/session/local_session.hpp"

#include <algorithm>
#include <chrono>
#include <stdexcept>
#include <utility>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "membrane/remesh/import.hpp"
#include "membrane/remesh/remesh.hpp"

namespace membrane::session {

geometry::GridField sceneGeometry(const protocol::Scene& scene, const std::filesystem::path& sceneFile, const Log& log) {
  const auto& g = scene.geometry;
  if (g.isSphere()) {
    return g.sphereBaseLevel ? geometry::subdividedSpherePositions(g.level, *g.sphereBaseLevel) : geometry::spherePositions(g.level);
  }
  const std::filesystem::path path = *protocol::geometryPath(scene, sceneFile);
  if (path.extension() == ".mgrid") {
    const protocol::Mgrid mgrid = protocol::readMgrid(path);
    if (mgrid.level != g.level) {
      throw std::invalid_argument(path.string() + ": the grid is level " + std::to_string(mgrid.level) +
                                  ", the scene's geometry.level says " + std::to_string(g.level));
    }
    geometry::GridField field(mgrid.level, 3);
    std::copy(mgrid.positions.begin(), mgrid.positions.end(), field.values().begin());
    return field;
  }
  if (log) log("re-meshing " + path.string() + " at level " + std::to_string(g.level));
  const remesh::ImportedMesh imported = remesh::importMesh(path);
  remesh::RemeshOptions options;
  options.level = g.level;
  return remesh::remesh(imported.mesh, options).positions;
}

geometry::GridField atLevel(geometry::GridField surface, int level, protocol::CornerRule corner) {
  if (level > surface.level()) return geometry::subdivideTo(surface, level, corner);
  if (level < surface.level()) return geometry::restrictTo(surface, level);
  return surface;
}

physics::Material material(const protocol::Material& m) { return {m.tension, m.density, m.damping, m.foundation}; }

physics::SimulationSettings simulationSettings(const protocol::IntegratorSettings& s) {
  physics::SimulationSettings out;
  out.method = std::string(protocol::toString(s.method));
  out.tolerances.absolute = s.absolute();
  out.tolerances.relative = s.relative();
  out.tolerances.minStep = s.minStep;
  out.tolerances.maxStep = s.maxStep;
  out.dt = s.dt;
  out.stiffAuto = s.stiff == protocol::StiffnessDetection::Auto;
  out.stiffnessUpdateSteps = s.stiffnessUpdateSteps;
  return out;
}

LocalSession::Surface LocalSession::buildSurface(const protocol::Scene& scene, const std::filesystem::path& sceneFile,
                                                 int level, const Log& log) {
  const auto start = std::chrono::steady_clock::now();
  geometry::GridField rest = atLevel(sceneGeometry(scene, sceneFile, log), level, scene.subdivision.corner);
  return {std::move(rest), std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()};
}

LocalSession::LocalSession(protocol::Scene scene, const std::filesystem::path& sceneFile, Options options)
    : LocalSession(scene, options.level.value_or(scene.levels.physics),
                   buildSurface(scene, sceneFile, options.level.value_or(scene.levels.physics), options.log), options.log) {}

LocalSession::LocalSession(const protocol::Scene& scene, int level, const Surface& surface, const Log& log)
    : scene_(scene),
      level_(level),
      setupSeconds_(surface.seconds),
      simulator_(surface.rest, material(scene.material), simulationSettings(scene.integrator), scene.pokes) {
  simulator_.log = log;
}

}  // namespace membrane::session
