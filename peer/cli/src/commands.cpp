#include "membrane/cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <ostream>
#include <sstream>
#include <stdexcept>

#ifdef MEMBRANE_WITH_BENCH
#include "membrane/bench/subdivide_bench.hpp"
#endif

namespace membrane::cli {

int runPeerCommand(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"membrane-peer: builds, subdivides and (in later versions) simulates and shares a membrane surface"};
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
