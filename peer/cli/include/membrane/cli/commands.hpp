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
#include <vector>

#include "membrane/cli/exit_status.hpp"
#include "membrane/geometry/butterfly.hpp"
#include "membrane/net/rate_limit.hpp"
#include "membrane/protocol/scene.hpp"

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

/// A poke given on the command line: FACE,FORCE,ONSET,DURATION on the physics level's grid.
struct PokeSpec {
  std::uint32_t face = 0;
  double force = 0;     // N along the outward normal
  double onset = 0;     // s after the peer starts
  double duration = 0;  // s
};

/// What host and join share: one peer of a session.
struct PeerRunOptions {
  std::string coordinator;                 // http://HOST:PORT
  std::string udp = "127.0.0.1:0";         // this peer's UDP address (port 0: any free one)
  protocol::PeerRole role = protocol::PeerRole::Actor;
  std::vector<PokeSpec> pokes;             // this peer's own pokes; the first is its point of interest
  std::optional<double> seconds;           // wall-clock seconds to run; default until Ctrl-C or SIGTERM
  std::optional<std::string> faults;       // a fault injector in front of the UDP socket (net::parseFaultConfig)
  std::optional<std::filesystem::path> stateOut;  // at the end: this peer's replica (x of every node) and owned nodes, JSON
  double maxPacketRate = net::kDefaultDatagramsPerSecond;  // datagrams a second per sender address; 0: no limit
};

struct HostOptions {
  std::filesystem::path scene;
  std::optional<double> heartbeat;         // the session's heartbeat timeout (s); default the coordinator's
  bool isPrivate = false;                  // observers need the viewer token printed
  PeerRunOptions run;
};

struct JoinOptions {
  std::string session;                     // the host's session id
  std::string token;                       // the owner token the host printed
  PeerRunOptions run;
};

/// Creates a session on the coordinator from a scene (geometry built, read or re-meshed and
/// uploaded), joins it as an actor, prints {"type":"joined",...} with the session id and the
/// owner token, then runs as join does. Exit 2 with one line for what the user can fix: a scene
/// the coordinator or this peer refuses (the field named), an unreachable coordinator, a UDP
/// address that cannot be bound.
int runHost(const HostOptions& options, std::ostream& out, std::ostream& err);
/// Joins a session and runs until --seconds, Ctrl-C or SIGTERM: the wall clock paces the
/// simulation, the control WebSocket brings re-plans and routed pokes, tiles go over UDP; then
/// leaves and prints one JSON summary. Exit 2 for a wrong token, an unknown session, an
/// unreachable coordinator.
int runJoin(const JoinOptions& options, std::ostream& out, std::ostream& err);

/// membrane-peer's whole command line; returns the exit status.
int runPeerCommand(int argc, char** argv, std::ostream& out, std::ostream& err);

}  // namespace membrane::cli
