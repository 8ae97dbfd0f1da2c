#pragma once
// peer/session: what a scene needs, composed: the scene's surface (built, read or re-meshed)
// at the physics level, and the simulator with the scene's material, integrator and pokes.
// The one place that ties the parts of a peer together (DESIGN.md, "Parts"); the network
// exchange and rendering on demand join it here. It may use every part of peer/ and
// protocol/; nothing in peer/ but the commands (peer/cli) uses it.
//
// This header: the scene's parts as the one-peer run (membrane-peer simulate) and the
// benchmarks build them, and LocalSession, one scene on one peer (no sockets, no renderer).

#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/physics/simulator.hpp"
#include "membrane/protocol/corner_rule.hpp"
#include "membrane/protocol/scene.hpp"

namespace membrane::session {

/// Where a session says what it is doing (one line, no newline); empty: silence.
using Log = std::function<void(const std::string& line)>;

/// The scene's surface at its geometry level (scene.geometry.level): the sphere built
/// (projected back after each level from sphere_base_level when set), the .mgrid read, or any
/// other mesh imported and re-meshed (logged: it takes seconds). sceneFile is where the scene
/// was read from: relative geometry paths are resolved from its folder. invalid_argument for a
/// .mgrid of another level than the scene says; the reader's and remesher's errors otherwise.
geometry::GridField sceneGeometry(const protocol::Scene& scene, const std::filesystem::path& sceneFile, const Log& log = {});

/// surface at `level`: subdivided (butterfly, with `corner` at the tetrahedron's vertices) when
/// finer, restricted exactly when coarser, unchanged when equal.
geometry::GridField atLevel(geometry::GridField surface, int level, protocol::CornerRule corner);

/// The scene's material and integrator in the physics' terms.
physics::Material material(const protocol::Material& material);
physics::SimulationSettings simulationSettings(const protocol::IntegratorSettings& integrator);

/// One scene on one peer: the surface at the physics level (the scene's levels.physics unless
/// `level` says otherwise) and its simulator, which the caller advances.
class LocalSession {
 public:
  struct Options {
    std::optional<int> level;  // the physics level; default the scene's levels.physics
    Log log;                   // re-meshing and the simulator's integrator switches
  };

  /// The scene as read from sceneFile (relative geometry paths are resolved from its folder).
  LocalSession(protocol::Scene scene, const std::filesystem::path& sceneFile, Options options);

  const protocol::Scene& scene() const { return scene_; }
  int level() const { return level_; }
  /// Seconds spent building the surface (sphere, read or re-mesh, and subdivision).
  double setupSeconds() const { return setupSeconds_; }
  physics::Simulator& simulator() { return simulator_; }
  const physics::Simulator& simulator() const { return simulator_; }

 private:
  struct Surface {
    geometry::GridField rest;  // at the physics level
    double seconds;            // to build it
  };
  static Surface buildSurface(const protocol::Scene& scene, const std::filesystem::path& sceneFile, int level, const Log& log);
  LocalSession(const protocol::Scene& scene, int level, const Surface& surface, const Log& log);

  protocol::Scene scene_;
  int level_;
  double setupSeconds_;
  physics::Simulator simulator_;
};

}  // namespace membrane::session
