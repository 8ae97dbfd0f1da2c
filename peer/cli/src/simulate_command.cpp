// membrane-peer simulate SCENE --seconds S: one scene on one peer, with no sockets and no
// renderer (issue 4, section 7). The scene's geometry is built (sphere), read (.mgrid) or
// re-meshed (any mesh), brought to the physics level, and simulated with the scene's material,
// integrator and pokes; --trace writes one JSON line per frame, the summary goes to stdout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

#include "membrane/cli/commands.hpp"
#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/import.hpp"
#include "membrane/geometry/mesh_export.hpp"
#include "membrane/geometry/remesh.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/geometry/surface.hpp"
#include "membrane/physics/simulator.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "membrane/protocol/scene.hpp"

namespace membrane::cli {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// The scene's surface at its geometry level.
geometry::GridField sceneGeometry(const protocol::Scene& scene, const std::filesystem::path& sceneFile, std::ostream& err) {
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
  err << "simulate: re-meshing " << path.string() << " at level " << g.level << "\n";
  const geometry::ImportedMesh imported = geometry::importMesh(path);
  geometry::RemeshOptions options;
  options.level = g.level;
  return geometry::remesh(imported.mesh, options).positions;
}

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

double largestDisplacement(const physics::State& s) {
  double m = 0;
  for (double x : s.x) m = std::max(m, std::abs(x));
  return m;
}

}  // namespace

int runSimulate(const SimulateOptions& o, std::ostream& out, std::ostream& err) {
  const protocol::Scene scene = protocol::loadScene(o.scene);
  const auto start = Clock::now();
  geometry::GridField surface = sceneGeometry(scene, o.scene, err);
  const int level = o.level.value_or(scene.levels.physics);
  if (level > surface.level()) surface = geometry::subdivideTo(surface, level, scene.subdivision.corner);
  else if (level < surface.level()) surface = geometry::restrictTo(surface, level);
  const double setupSeconds = since(start);

  const physics::Material material{scene.material.tension, scene.material.density, scene.material.damping, scene.material.foundation};
  physics::Simulator sim(surface, material, simulationSettings(scene.integrator), scene.pokes);
  sim.log = [&](const std::string& line) { err << "simulate: " << line << "\n"; };

  std::ofstream trace;
  if (o.trace) {
    trace.open(*o.trace);
    if (!trace) throw std::runtime_error(o.trace->string() + ": cannot open for writing");
  }
  auto traceLine = [&] {
    if (!trace.is_open()) return;
    const auto& stats = sim.stats();
    trace << nlohmann::json{{"t", sim.state().t},
                            {"method", sim.method()},
                            {"steps", stats.acceptedSteps},
                            {"rejected", stats.rejectedSteps},
                            {"rhs_evals", stats.rhsEvaluations},
                            {"energy", sim.energy()},
                            {"max_abs_x", largestDisplacement(sim.state())}}
                 .dump()
          << "\n";
  };

  err << "simulate: " << scene.name << ": level " << level << ", " << sim.size() << " nodes, " << sim.method() << ", "
      << scene.pokes.size() << " poke(s), " << o.seconds << " s simulated\n";
  traceLine();
  const auto run = Clock::now();
  physics::RunReport report;
  // A frame shorter than a fixed step would cut every step short: frames are then one step.
  const double frame = o.frame.value_or(std::max(1.0 / 60, scene.integrator.dt.value_or(0.0)));
  const int frames = std::max(1, int(std::ceil(o.seconds / frame - 1e-9)));
  int lastPercent = -1;
  for (int k = 1; k <= frames; ++k) {
    const double t = std::min(o.seconds, k * frame);
    report = sim.advanceTo(t);
    traceLine();
    if (report.outcome != physics::RunOutcome::Completed) break;
    const int percent = int(100.0 * t / o.seconds);
    if (o.progress && percent / 10 != lastPercent / 10) {
      err << "simulate: t = " << t << " s (" << percent << "%), " << sim.stats().acceptedSteps << " steps, " << since(run) << " s\n";
      lastPercent = percent;
    }
  }
  const double runSeconds = since(run);
  const auto& stats = sim.stats();
  nlohmann::json summary{{"scene", scene.name},
                         {"level", level},
                         {"distinct_nodes", sim.size()},
                         {"method", scene.integrator.method == protocol::IntegratorMethod::Auto ? "auto" : std::string(sim.method())},
                         {"method_at_end", sim.method()},
                         {"outcome", physics::toString(report.outcome)},
                         {"t", sim.state().t},
                         {"steps", stats.acceptedSteps},
                         {"rejected_steps", stats.rejectedSteps},
                         {"rhs_evals", stats.rhsEvaluations},
                         {"factorizations", stats.factorizations},
                         {"stiffness_assemblies", stats.stiffnessAssemblies},
                         {"energy", sim.energy()},
                         {"max_abs_x", largestDisplacement(sim.state())},
                         {"setup_seconds", setupSeconds},
                         {"seconds", runSeconds},
                         {"realtime_factor", runSeconds > 0 ? sim.state().t / runSeconds : 0.0}};
  if (stats.switchedAt) summary["switched_at"] = *stats.switchedAt;
  if (!report.message.empty()) summary["message"] = report.message;
  out << summary.dump() << "\n";
  if (o.exportMesh) geometry::exportMesh(geometry::toSurfaceMesh(sim.deformed(), true), *o.exportMesh);
  if (report.outcome != physics::RunOutcome::Completed) {
    err << "simulate: stopped: " << report.message << "\n";
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace membrane::cli
