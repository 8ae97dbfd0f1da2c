// membrane-peer simulate SCENE --seconds S: one scene on one peer, with no sockets and no
// renderer (issue 4, section 7). session::LocalSession builds the scene's surface (sphere, .mgrid
// or any mesh re-meshed) at the physics level and its simulator; this command advances it frame
// by frame: --trace writes one JSON line per frame, the summary goes to stdout.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <ostream>
#include <string>

#include <nlohmann/json.hpp>

#include "membrane/cli/commands.hpp"
#include "membrane/geometry/mesh_export.hpp"
#include "membrane/geometry/surface.hpp"
#include "membrane/physics/simulator.hpp"
#include "membrane/protocol/scene.hpp"
#include "membrane/session/local_session.hpp"

namespace membrane::cli {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

double largestDisplacement(const physics::State& s) {
  double m = 0;
  for (double x : s.x) m = std::max(m, std::abs(x));
  return m;
}

}  // namespace

int runSimulate(const SimulateOptions& o, std::ostream& out, std::ostream& err) {
  session::LocalSession local(protocol::loadScene(o.scene), o.scene,
                              {.level = o.level, .log = [&](const std::string& line) { err << "simulate: " << line << "\n"; }});
  const protocol::Scene& scene = local.scene();
  const int level = local.level();
  physics::Simulator& sim = local.simulator();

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
                         {"setup_seconds", local.setupSeconds()},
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
