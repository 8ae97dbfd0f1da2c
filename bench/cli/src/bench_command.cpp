// membrane-bench's command line: one function a benchmark binds its options to CLI11 and says
// what runs it; the benchmarks themselves are the libraries of bench/.
#include "membrane/bench_cli/bench_command.hpp"

#include <algorithm>
#include <memory>
#include <ostream>
#include <string>
#include <vector>

#include "membrane/bench/network_bench.hpp"
#include "membrane/bench/partition_bench.hpp"
#include "membrane/bench/physics_bench.hpp"
#include "membrane/bench/remesh_bench.hpp"
#ifdef MEMBRANE_WITH_RENDER
#include "membrane/bench/render_bench.hpp"
#include "membrane/bench/render_system_bench.hpp"
#endif
#include "membrane/bench/stability_bench.hpp"
#include "membrane/bench/subdivide_bench.hpp"
#include "membrane/bench/work_precision_bench.hpp"
#include "membrane/cli/subcommands.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::bench_cli {
namespace {

using cli::kExitOk;
using cli::Subcommand;

// JSON lines are every benchmark's only output; --json is accepted so that scripts can say so.
void addJsonFlag(CLI::App* command) {
  command->add_flag("--json")->description("JSON lines on standard output (the only format; accepted for scripts)");
}

Subcommand addSubdivide(CLI::App& app) {
  auto options = std::make_shared<bench::SubdivideBenchOptions>();
  auto* command = app.add_subcommand(
      "subdivide", "Butterfly subdivision on the grid against OpenMesh's ModifiedButterflyT, and memory bandwidth (STREAM triad)");
  addJsonFlag(command);
  command->add_option("--levels", options->levels, "input levels (space or comma separated)")
      ->delimiter(',')
      ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel - 1))
      ->capture_default_str();
  command->add_option("--repetitions", options->repetitions, "timed runs per measurement (median reported)")
      ->check(CLI::Range(5, 1000))
      ->capture_default_str();
  return {command, [options](std::ostream& out, std::ostream& err) {
            bench::runSubdivideBench(*options, out, &err);
            return kExitOk;
          }};
}

Subcommand addRemesh(CLI::App& app) {
  struct Parsed {
    std::vector<int> levels = bench::remeshBenchOptions(bench::RemeshBenchSize::Full).levels;
    bool quick = false;
  };
  auto p = std::make_shared<Parsed>();
  auto* command = app.add_subcommand(
      "remesh", "Re-meshing procedural genus-0 inputs: time against the targets, error per level, the fidelity "
                "trade-off, exact against raster lookup");
  addJsonFlag(command);
  auto* levels = command->add_option("--levels", p->levels, "levels of the error-against-time sweep (3,4,5 with --quick)")
                     ->delimiter(',')
                     ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel))
                     ->capture_default_str();
  command->add_flag("--quick", p->quick, "small inputs and fewer samples: a smoke test for CI");
  return {command, [p, levels](std::ostream& out, std::ostream& err) {
            bench::RemeshBenchOptions options =
                bench::remeshBenchOptions(p->quick ? bench::RemeshBenchSize::Quick : bench::RemeshBenchSize::Full);
            if (levels->count() > 0) options.levels = p->levels;
            bench::runRemeshBench(options, out, &err);
            return kExitOk;
          }};
}

Subcommand addWorkPrecision(CLI::App& app) {
  struct Parsed {
    bool quick = false;
    std::string csv, plot;
    std::vector<std::string> problems, integrators;
  };
  auto p = std::make_shared<Parsed>();
  auto* command = app.add_subcommand(
      "work-precision", "Error against run time for every integrator, with Boost.Odeint's rkf78, dopri5, cash_karp54, "
                        "velocity_verlet and McLachlan's symplectic stepper as the peers, on discrete modes of the "
                        "sphere (exact) and a poked non-spherical surface");
  addJsonFlag(command);
  command->add_flag("--quick", p->quick, "level-5 problems: a smoke test for CI");
  command->add_option("--csv", p->csv, "also write the points as CSV");
  command->add_option("--plot", p->plot, "also draw the work-precision diagram (PNG, with gnuplot)");
  command->add_option("--problems", p->problems, "problems to run (mode_l<L>, poked_blob, poked_blob_l<L>)")->delimiter(',');
  command->add_option("--integrators", p->integrators, "only these integrators, ours or odeint's (default: all)")->delimiter(',');
  return {command, [p](std::ostream& out, std::ostream& err) {
            auto options = bench::workPrecisionOptions(p->quick ? bench::WorkPrecisionSize::Quick : bench::WorkPrecisionSize::Full);
            options.integrators = p->integrators;
            if (!p->csv.empty()) options.csvPath = p->csv;
            if (!p->plot.empty()) options.plotPath = p->plot;
            if (!p->problems.empty()) options.problems = p->problems;
            bench::runWorkPrecisionBench(options, out, &err);
            return kExitOk;
          }};
}

Subcommand addStability(CLI::App& app) {
  struct Parsed {
    bool quick = false;
    int repeats = 1;
    std::vector<std::string> cases, integrators;
  };
  auto p = std::make_shared<Parsed>();
  auto* command = app.add_subcommand(
      "stability", "Stiff and extreme cases (tension, density, damping, poke force, fixed step, level, sliver triangles) "
                   "for every integrator: stable, unstable_detected, switched_to_implicit, budget_exhausted or failed");
  addJsonFlag(command);
  command->add_flag("--quick", p->quick, "the bounded subset the tests run");
  command->add_option("--cases", p->cases, "only these cases (names as in the output)")->delimiter(',');
  command->add_option("--integrators", p->integrators, "only these integrators")->delimiter(',');
  command->add_option("--repeats", p->repeats, "runs of each case and integrator; seconds is their median")
      ->check(CLI::Range(1, 101))
      ->capture_default_str();
  return {command, [p](std::ostream& out, std::ostream& err) {
            auto options = bench::stabilityBenchOptions(p->quick ? bench::StabilityBenchSize::Quick : bench::StabilityBenchSize::Full);
            options.only = p->cases;
            options.repeats = p->repeats;
            if (!p->integrators.empty()) options.integrators = p->integrators;
            bench::runStabilityBench(options, out, &err);
            return kExitOk;
          }};
}

Subcommand addPhysics(CLI::App& app) {
  struct Parsed {
    bool quick = false;
    std::vector<int> levels;
    std::string scene = "scenes/bench-sphere.json";
  };
  auto p = std::make_shared<Parsed>();
  auto* command = app.add_subcommand(
      "physics", "The membrane sweep's speed against STREAM and Eigen's sparse product, and each integrator's realtime "
                 "factor and error at t = 1 s, levels 6 to 9");
  addJsonFlag(command);
  command->add_flag("--quick", p->quick, "levels 6 and 7 only: a smoke test for CI");
  command->add_option("--levels", p->levels, "levels to run")->delimiter(',')->check(CLI::Range(3, 9));
  command->add_option("--scene", p->scene, "the benchmark's scene")->check(CLI::ExistingFile)->capture_default_str();
  return {command, [p](std::ostream& out, std::ostream& err) {
            auto options = bench::physicsBenchOptions(p->quick ? bench::PhysicsBenchSize::Quick : bench::PhysicsBenchSize::Full);
            if (!p->levels.empty()) options.levels = p->levels;
            options.scene = p->scene;
            bench::runPhysicsBench(options, out, &err);
            return kExitOk;
          }};
}

Subcommand addPartition(CLI::App& app) {
  auto options = std::make_shared<bench::PartitionBenchOptions>();
  auto* command = app.add_subcommand("partition", "The partition planner against METIS on the same tile graph");
  addJsonFlag(command);
  command->add_flag("--quick", options->quick, "levels 6 and 7 only, fewer repeats (for tests)");
  command->add_option("--levels", options->levels, "grid levels")->delimiter(',')->check(CLI::Range(4, 11));
  command->add_option("--actors", options->actors, "actor counts")->delimiter(',')->check(CLI::Range(1, 64));
  return {command, [options](std::ostream& out, std::ostream& err) { return bench::runPartitionBench(*options, out, err); }};
}

Subcommand addNetwork(CLI::App& app) {
  auto options = std::make_shared<bench::NetworkBenchOptions>();
  auto* command = app.add_subcommand(
      "network", "Peers on loopback: replication's bandwidth and error per encoding (raw, quantised by bits, delta, zstd) "
                 "at 30 Hz between two tile exchanges, the surface moved by the scene's simulation");
  addJsonFlag(command);
  command->add_option("--scene", options->scene, "the scene that moves the surface")->check(CLI::ExistingFile)->capture_default_str();
  command->add_option("--level", options->level, "physics and network level")->check(CLI::Range(4, 8))->capture_default_str();
  command->add_option("--seconds", options->seconds, "simulated seconds replicated")->check(CLI::PositiveNumber)->capture_default_str();
  command->add_option("--hz", options->hz, "replication rate")->check(CLI::PositiveNumber)->capture_default_str();
  command->add_option("--bits", options->bits, "quantisation depths, with delta and zstd")
      ->delimiter(',')
      ->check(CLI::Range(1, 32));
  command->add_option("--cases", options->cases, "which lines to measure (bandwidth, coupling, sleep, speedup)")
      ->delimiter(',')
      ->check(CLI::IsMember({"bandwidth", "coupling", "sleep", "speedup"}))
      ->capture_default_str();
  return {command, [options](std::ostream& out, std::ostream& err) { return bench::runNetworkBench(*options, out, err); }};
}

#ifdef MEMBRANE_WITH_RENDER
Subcommand addRender(CLI::App& app) {
  struct Parsed {
    bench::RenderBenchOptions frames;
    bench::RenderSystemBenchOptions system;
    std::vector<std::string> cases{"frame", "observers", "poke_to_pixels"};
  };
  auto p = std::make_shared<Parsed>();
  auto* command = app.add_subcommand(
      "render", "Frames of a level-8 surface off-screen (OSMesa, one core) with JPEG: fps, the level drawn and its cost "
                "in PSNR, bytes a frame, against the plain Gouraud drawing of the full level; then the whole path with "
                "a coordinator and peers: fps per observer (1, 4, 16 cameras) and poke to pixels");
  addJsonFlag(command);
  command->add_option("--cases", p->cases, "which lines to measure (frame, observers, poke_to_pixels)")
      ->delimiter(',')
      ->check(CLI::IsMember({"frame", "observers", "poke_to_pixels"}))
      ->capture_default_str();
  command->add_option("--frames", p->frames.frames, "timed frames per frame line (median reported)")
      ->check(CLI::Range(5, 10000))
      ->capture_default_str();
  command->add_option("--edge-pixels", p->frames.edgePixels, "the renderer's level knob: on-screen edge length")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command->add_option("--images", p->frames.images, "write each frame line's last frame into this folder (JPEG)");
  command->add_option("--quality", p->frames.quality, "JPEG quality")->check(CLI::Range(1, 100))->capture_default_str();
  command->add_option("--scene", p->system.scene, "the observed scene of the whole-path lines")->check(CLI::ExistingFile)->capture_default_str();
  command->add_option("--coordinator-binary", p->system.coordinator, "membrane-coordinator (default: beside this program in the build tree)");
  command->add_option("--peer-binary", p->system.peer, "membrane-peer (default: beside this program in the build tree)");
  command->add_flag_callback("--quick", [p] {
    p->frames.frames = 5;
    p->frames.level = 6;
    p->frames.sizes = {{320, 240}};
    p->frames.sweepLevels = {4, 5};
    p->system.observers = {1, 2};
    p->system.seconds = 1;
    p->system.pokes = 5;
    p->system.width = 320;
    p->system.height = 240;
  }, "a level-6 surface at 320x240, 5 frames; 1 and 2 observers for a second, 5 pokes: a smoke test for CI");
  return {command, [p](std::ostream& out, std::ostream& err) {
            const auto wants = [&](const char* c) { return std::find(p->cases.begin(), p->cases.end(), c) != p->cases.end(); };
            if (wants("frame")) bench::runRenderBench(p->frames, out, &err);
            if (wants("observers") || wants("poke_to_pixels")) {
              bench::RenderSystemBenchOptions system = p->system;
              if (!wants("observers")) system.observers.clear();
              if (!wants("poke_to_pixels")) system.pokes = 0;
              bench::runRenderSystemBench(system, out, &err);
            }
            return kExitOk;
          }};
}
#endif

}  // namespace

int runBenchCommand(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"membrane-bench: membrane against the library a user would pick instead, measured in one run "
               "(JSON lines on standard output, progress on standard error)"};
  app.name("membrane-bench");
  app.require_subcommand(1);
  const std::vector<Subcommand> subcommands{addSubdivide(app), addRemesh(app),  addWorkPrecision(app),
                                            addStability(app), addPhysics(app), addPartition(app),
                                            addNetwork(app)
#ifdef MEMBRANE_WITH_RENDER
                                            , addRender(app)
#endif
  };
  return cli::runSubcommands(app, subcommands, argc, argv, out, err);
}

}  // namespace membrane::bench_cli
