#include "membrane/cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <ostream>
#include <sstream>
#include <stdexcept>

#ifdef MEMBRANE_WITH_BENCH
#include "membrane/bench/remesh_bench.hpp"
#include "membrane/bench/subdivide_bench.hpp"
#include "membrane/bench/physics_bench.hpp"
#include "membrane/bench/stability_bench.hpp"
#include "membrane/bench/work_precision_bench.hpp"
#endif

namespace membrane::cli {

int runPeerCommand(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"membrane-peer: builds, subdivides, re-meshes and simulates a membrane surface (sharing it with other peers comes later)"};
  app.require_subcommand(1);

  SphereOptions sphere;
  std::string sphereCorner = "zorin";
  std::string sphereOutput;
  auto* sphereCmd = app.add_subcommand("sphere", "Build the grid's sphere at one level, subdivide it to a finer one, "
                                                 "print sizes and times, and write the finest mesh");
  sphereCmd->add_option("--level", sphere.level, "level the sphere is built at (central projection)")
      ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel))
      ->capture_default_str();
  sphereCmd->add_option("--to", sphere.toLevel, "level to subdivide to")
      ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel))
      ->capture_default_str();
  sphereCmd->add_option("--corner", sphereCorner, "rule at the tetrahedron's four valence-3 vertices")
      ->check(CLI::IsMember({"zorin", "paper"}))
      ->capture_default_str();
  sphereCmd->add_option("-o,--output", sphereOutput, "file to write: a mesh (.ply binary, .obj) with vertex normals, or the grid (.mgrid)");
  sphereCmd->add_flag("--json", sphere.json, "one JSON object per level instead of the table");

  ShapeOptions shape;
  auto* shapeCmd = app.add_subcommand("shape", "Write a procedural closed genus-0 shape, an input to try remesh on");
  shapeCmd->add_option("name", shape.name, "ellipsoid, blob (star-shaped, deep dents), tube (a bent C, not star-shaped), uneven-blob")
      ->required()
      ->check(CLI::IsMember({"ellipsoid", "blob", "tube", "uneven-blob"}));
  shapeCmd->add_option("-o,--output", shape.output, "mesh file (.ply, .obj, .glb)")->required();
  shapeCmd->add_option("--detail", shape.detail, "subdivisions of the icosahedron (tube: 16 x detail segments)")
      ->check(CLI::Range(0, 8))
      ->capture_default_str();
  shapeCmd->add_option("--axes", shape.axes, "ellipsoid semi-axes a b c")->delimiter(',')->expected(3)->check(CLI::PositiveNumber);
  shapeCmd->add_option("--depth", shape.depth, "blob: depth of the bumps and dents")->check(CLI::Range(0.0, 0.9))->capture_default_str();
  shapeCmd->add_option("--seed", shape.seed, "blob, uneven-blob: random seed")->capture_default_str();

  RemeshCommandOptions remesh;
  std::string remeshLookup = "exact";
  auto* remeshCmd = app.add_subcommand("remesh", "Re-mesh a closed genus-0 triangle mesh onto the tetrahedral grid and write it as .mgrid");
  remeshCmd->add_option("input", remesh.input, "mesh file (OBJ, PLY, STL, OFF, glTF 2, 3DS, Collada, ...)")->required();
  remeshCmd->add_option("-o,--output", remesh.output, "the .mgrid file to write")->required();
  remeshCmd->add_option("--level", remesh.level, "grid level")->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel))->capture_default_str();
  remeshCmd->add_option("--report", remesh.report, "write a JSON report: sizes, seconds per stage, error, area uniformity");
  remeshCmd->add_option("--export", remesh.exportMesh, "also write the re-meshed surface (.ply or .obj)");
  remeshCmd->add_option("--lookup", remeshLookup, "exact (spatial index on the sphere) or raster (the paper's, off-screen GL)")
      ->check(CLI::IsMember({"exact", "raster"}))
      ->capture_default_str();
  remeshCmd->add_option("--fidelity", remesh.fidelity, "grid density: 0 uniform areas on the sphere .. 1 following the input's surface")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  remeshCmd->add_option("--samples", remesh.distanceSamples, "sample points per surface for the error figures")
      ->check(CLI::Range(std::size_t(100), std::size_t(10000000)))
      ->capture_default_str();
  remeshCmd->add_flag("--compare-lookups", remesh.compareLookups,
                      "run both lookups (exact and raster) on the same map and report their times and largest difference");
  remeshCmd->add_flag("!--no-progress", remesh.progress, "no progress bar (there is none when standard error is not a terminal)");

  SimulateOptions simulate;
  auto* simulateCmd = app.add_subcommand("simulate", "Run one scene on one peer (no sockets, no renderer) and print a JSON summary");
  simulateCmd->add_option("scene", simulate.scene, "scene file (scenes/*.json)")->required()->check(CLI::ExistingFile);
  simulateCmd->add_option("--seconds", simulate.seconds, "simulated time")->check(CLI::Range(0.0, 1e6))->capture_default_str();
  simulateCmd->add_option("--level", simulate.level, "physics level (default: the scene's levels.physics)")
      ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel));
  simulateCmd->add_option("--frame", simulate.frame, "seconds of simulated time between trace lines (default 1/60, or the scene's dt if longer)")
      ->check(CLI::Range(1e-6, 1e6));
  simulateCmd->add_option("--trace", simulate.trace, "write JSON lines (t, method, steps, energy, max_abs_x) once per frame");
  simulateCmd->add_option("--export", simulate.exportMesh, "write the deformed surface at the end (.ply, .obj)");
  simulateCmd->add_flag("!--no-progress", simulate.progress, "no progress lines on standard error");

#ifdef MEMBRANE_WITH_BENCH
  auto* benchCmd = app.add_subcommand("bench", "Benchmarks that compare membrane with the library a user would pick instead");
  benchCmd->require_subcommand(1);
  bench::SubdivideBenchOptions subdivideBench;
  bool subdivideJson = false;
  auto* subdivideCmd = benchCmd->add_subcommand(
      "subdivide", "Butterfly subdivision on the grid against OpenMesh's ModifiedButterflyT, and memory bandwidth (STREAM triad)");
  subdivideCmd->add_flag("--json", subdivideJson, "JSON lines on standard output (the only format)");
  subdivideCmd->add_option("--levels", subdivideBench.levels, "input levels (space or comma separated)")
      ->delimiter(',')
      ->capture_default_str();
  subdivideCmd->add_option("--repetitions", subdivideBench.repetitions, "timed runs per measurement (median reported)")
      ->check(CLI::Range(5, 1000))
      ->capture_default_str();

  std::vector<int> remeshBenchLevels = bench::remeshBenchOptions(bench::RemeshBenchSize::Full).levels;
  bool remeshBenchJson = false;
  bool remeshBenchQuick = false;
  auto* remeshBenchCmd = benchCmd->add_subcommand(
      "remesh", "Re-meshing procedural genus-0 inputs: time against the targets, error per level, the fidelity "
                "trade-off, exact against raster lookup");
  remeshBenchCmd->add_flag("--json", remeshBenchJson, "JSON lines on standard output (the only format)");
  auto* remeshBenchLevelsOption =
      remeshBenchCmd->add_option("--levels", remeshBenchLevels, "levels of the error-against-time sweep (3,4,5 with --quick)")
          ->delimiter(',')
          ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel))
          ->capture_default_str();
  remeshBenchCmd->add_flag("--quick", remeshBenchQuick, "small inputs and fewer samples: a smoke test for CI");

  bool workPrecisionJson = false, workPrecisionQuick = false;
  std::string workPrecisionCsv, workPrecisionPlot;
  std::vector<std::string> workPrecisionProblems;
  auto* workPrecisionCmd = benchCmd->add_subcommand(
      "work-precision", "Error against run time for every integrator, with Boost.Odeint's rkf78, dopri5 and cash_karp54 "
                        "as the peers, on discrete modes of the sphere (exact) and a poked non-spherical surface");
  workPrecisionCmd->add_flag("--json", workPrecisionJson, "JSON lines on standard output (the only format)");
  workPrecisionCmd->add_flag("--quick", workPrecisionQuick, "level-5 problems: a smoke test for CI");
  workPrecisionCmd->add_option("--csv", workPrecisionCsv, "also write the points as CSV");
  workPrecisionCmd->add_option("--plot", workPrecisionPlot, "also draw the work-precision diagram (PNG, with gnuplot)");
  workPrecisionCmd->add_option("--problems", workPrecisionProblems, "problems to run (mode_l<L>, poked_blob, poked_blob_l<L>)")
      ->delimiter(',');

  bool stabilityJson = false, stabilityQuick = false;
  std::vector<std::string> stabilityCases, stabilityIntegrators;
  auto* stabilityCmd = benchCmd->add_subcommand(
      "stability", "Stiff and extreme cases (tension, density, damping, poke force, fixed step, level, sliver triangles) "
                   "for every integrator: stable, unstable_detected, switched_to_implicit, budget_exhausted or failed");
  stabilityCmd->add_flag("--json", stabilityJson, "JSON lines on standard output (the only format)");
  stabilityCmd->add_flag("--quick", stabilityQuick, "the bounded subset the tests run");
  stabilityCmd->add_option("--cases", stabilityCases, "only these cases (names as in the output)")->delimiter(',');
  stabilityCmd->add_option("--integrators", stabilityIntegrators, "only these integrators")->delimiter(',');

  bool physicsJson = false, physicsQuick = false;
  std::vector<int> physicsLevels;
  std::string physicsScene = "scenes/bench-sphere.json";
  auto* physicsCmd = benchCmd->add_subcommand(
      "physics", "The membrane sweep's speed against STREAM and Eigen's sparse product, and each integrator's realtime "
                 "factor and error at t = 1 s, levels 6 to 9");
  physicsCmd->add_flag("--json", physicsJson, "JSON lines on standard output (the only format)");
  physicsCmd->add_flag("--quick", physicsQuick, "levels 6 and 7 only: a smoke test for CI");
  physicsCmd->add_option("--levels", physicsLevels, "levels to run")->delimiter(',')->check(CLI::Range(3, 9));
  physicsCmd->add_option("--scene", physicsScene, "the benchmark's scene")->check(CLI::ExistingFile)->capture_default_str();
#endif

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    std::ostringstream o, x;
    const int status = app.exit(e, o, x);
    out << o.str();
    err << x.str();
    return status == 0 ? kExitOk : kExitUsage;
  }

  try {
    if (sphereCmd->parsed()) {
      sphere.corner = protocol::parseCornerRule(sphereCorner);
      if (!sphereOutput.empty()) sphere.output = sphereOutput;
      return runSphere(sphere, out, err);
    }
    if (shapeCmd->parsed()) return runShape(shape, out, err);
    if (simulateCmd->parsed()) return runSimulate(simulate, out, err);
    if (remeshCmd->parsed()) {
      remesh.lookup = remeshLookup == "raster" ? LookupMethod::Raster : LookupMethod::Exact;
      return runRemesh(remesh, out, err);
    }
#ifdef MEMBRANE_WITH_BENCH
    if (subdivideCmd->parsed()) {
      for (const int level : subdivideBench.levels) {
        if (level < protocol::kMinLevel || level >= protocol::kMaxLevel) {
          err << "membrane-peer bench subdivide: --levels: " << level << " is not a level that can be subdivided ("
              << protocol::kMinLevel << ".." << protocol::kMaxLevel - 1 << ")\n";
          return kExitUsage;
        }
      }
      (void)subdivideJson;
      bench::runSubdivideBench(subdivideBench, out, &err);
      return kExitOk;
    }
    if (remeshBenchCmd->parsed()) {
      bench::RemeshBenchOptions options =
          bench::remeshBenchOptions(remeshBenchQuick ? bench::RemeshBenchSize::Quick : bench::RemeshBenchSize::Full);
      if (remeshBenchLevelsOption->count() > 0) options.levels = remeshBenchLevels;
      (void)remeshBenchJson;
      bench::runRemeshBench(options, out, &err);
      return kExitOk;
    }
    if (workPrecisionCmd->parsed()) {
      auto options = bench::workPrecisionOptions(workPrecisionQuick ? bench::WorkPrecisionSize::Quick : bench::WorkPrecisionSize::Full);
      if (!workPrecisionCsv.empty()) options.csvPath = workPrecisionCsv;
      if (!workPrecisionPlot.empty()) options.plotPath = workPrecisionPlot;
      if (!workPrecisionProblems.empty()) options.problems = workPrecisionProblems;
      (void)workPrecisionJson;
      bench::runWorkPrecisionBench(options, out, &err);
      return kExitOk;
    }
    if (stabilityCmd->parsed()) {
      auto options = bench::stabilityBenchOptions(stabilityQuick ? bench::StabilityBenchSize::Quick : bench::StabilityBenchSize::Full);
      options.only = stabilityCases;
      if (!stabilityIntegrators.empty()) options.integrators = stabilityIntegrators;
      (void)stabilityJson;
      bench::runStabilityBench(options, out, &err);
      return kExitOk;
    }
    if (physicsCmd->parsed()) {
      auto options = bench::physicsBenchOptions(physicsQuick ? bench::PhysicsBenchSize::Quick : bench::PhysicsBenchSize::Full);
      if (!physicsLevels.empty()) options.levels = physicsLevels;
      options.scene = physicsScene;
      (void)physicsJson;
      bench::runPhysicsBench(options, out, &err);
      return kExitOk;
    }
#endif
  } catch (const std::invalid_argument& e) {
    err << "membrane-peer: " << e.what() << "\n";
    return kExitUsage;
  } catch (const std::exception& e) {
    err << "membrane-peer: " << e.what() << "\n";
    return kExitFailure;
  }
  return kExitUsage;
}

}  // namespace membrane::cli
