#pragma once
// peer/cli: the commands of membrane-peer. Each command is a function over parsed options
// that writes to the given streams and returns the process exit status, so tests can call
// it without a process.

#include <filesystem>
#include <iosfwd>
#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "membrane/cli/exit_status.hpp"
#include "membrane/geometry/butterfly.hpp"

namespace membrane::cli {

struct SphereOptions {
  int level = 6;              // the sphere is built here (central projection of the grid)
  int toLevel = 9;            // then subdivided up to here
  geometry::CornerRule corner = geometry::CornerRule::Zorin;
  std::optional<std::filesystem::path> output;  // .ply or .obj with normals, or .mgrid
  bool json = false;          // one JSON object per level instead of the table
};

/// Builds the sphere, subdivides it level by level, prints one row per level (sizes, time,
/// the largest move of new nodes off their edge's midpoint, distance from the unit sphere)
/// and writes the finest level.
int runSphere(const SphereOptions& options, std::ostream& out, std::ostream& err);

enum class LookupMethod { Exact, Raster };

struct RemeshCommandOptions {
  std::filesystem::path input;
  std::filesystem::path output;                   // .mgrid
  int level = 6;
  std::optional<std::filesystem::path> report;    // JSON
  std::optional<std::filesystem::path> exportMesh;  // .ply / .obj of the re-meshed grid
  LookupMethod lookup = LookupMethod::Exact;
  double fidelity = 0.0;                          // domain embedding: 0 uniform areas .. 1 follow the input
  std::size_t distanceSamples = 100000;           // per surface, for hausdorff and rms_distance
  bool progress = true;                           // a progress bar, when err is a terminal
  bool compareLookups = false;                    // also run the other lookup; report both and their difference
};

/// Imports, validates, re-meshes and writes the .mgrid (and the report and export). Exit 2
/// with one line naming the file and the fault for bad input, and no output written.
int runRemesh(const RemeshCommandOptions& options, std::ostream& out, std::ostream& err);

struct ShapeOptions {
  std::string name;                 // ellipsoid, blob, tube, uneven-blob
  std::filesystem::path output;     // any format exportMesh writes
  int detail = 4;                   // icosphere subdivisions (ellipsoid, blob); segments / 4 for the tube
  std::array<double, 3> axes{1, 1, 1};  // ellipsoid semi-axes
  double depth = 0.5;               // blob bump depth
  std::uint32_t seed = 1;
};

/// Writes one of the procedural genus-0 shapes (remesh/shapes.hpp): inputs to try remesh on.
int runShape(const ShapeOptions& options, std::ostream& out, std::ostream& err);

struct SimulateOptions {
  std::filesystem::path scene;                       // a scene file (scenes/*.json)
  double seconds = 1.0;                              // simulated time
  std::optional<int> level;                          // the physics level; default the scene's levels.physics
  std::optional<double> frame;                       // s between trace lines; default 1/60 s, or the scene's dt if longer
  std::optional<std::filesystem::path> trace;        // JSON lines: t, method, steps, energy, max_abs_x per frame
  std::optional<std::filesystem::path> exportMesh;   // the deformed surface at the end (.ply, .obj)
  bool progress = true;
};

/// Runs one scene on one peer (no sockets, no renderer) and prints a JSON summary. Exit 1 when
/// a guard stopped the run (its message on err, the state rolled back), 2 for a bad scene.
int runSimulate(const SimulateOptions& options, std::ostream& out, std::ostream& err);

/// membrane-peer's whole command line; returns the exit status.
int runPeerCommand(int argc, char** argv, std::ostream& out, std::ostream& err);

}  // namespace membrane::cli
