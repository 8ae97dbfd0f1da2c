// membrane-peer's command line: one function a subcommand binds its options to CLI11 and
// says what runs it (commands.hpp has the commands themselves). The benchmarks are
// membrane-bench's (bench/cli), not this program's.
#include "membrane/cli/commands.hpp"

#include <charconv>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "membrane/cli/subcommands.hpp"

namespace membrane::cli {
namespace {

Subcommand addSphere(CLI::App& app) {
  struct Parsed {
    SphereOptions options;
    std::string corner = "zorin";
    std::string output;
  };
  auto p = std::make_shared<Parsed>();
  auto* command = app.add_subcommand("sphere", "Build the grid's sphere at one level, subdivide it to a finer one, "
                                               "print sizes and times, and write the finest mesh");
  command->add_option("--level", p->options.level, "level the sphere is built at (central projection)")
      ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel))
      ->capture_default_str();
  command->add_option("--to", p->options.toLevel, "level to subdivide to")
      ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel))
      ->capture_default_str();
  command->add_option("--corner", p->corner, "rule at the tetrahedron's four valence-3 vertices")
      ->check(CLI::IsMember({"zorin", "paper"}))
      ->capture_default_str();
  command->add_option("-o,--output", p->output, "file to write: a mesh (.ply binary, .obj) with vertex normals, or the grid (.mgrid)");
  command->add_flag("--json", p->options.json, "one JSON object per level instead of the table");
  return {command, [p](std::ostream& out, std::ostream& err) {
            SphereOptions options = p->options;
            options.corner = protocol::parseCornerRule(p->corner);
            if (!p->output.empty()) options.output = p->output;
            return runSphere(options, out, err);
          }};
}

Subcommand addShape(CLI::App& app) {
  auto options = std::make_shared<ShapeOptions>();
  auto* command = app.add_subcommand("shape", "Write a procedural closed genus-0 shape, an input to try remesh on");
  command->add_option("name", options->name,
                      "ellipsoid, blob (star-shaped, deep dents), tube (a bent C, not star-shaped), uneven-blob; limbs: dumbbell "
                      "(two balls, a long thin bar), star (eight thin arms), hand (a palm, four fingers and a thumb)")
      ->required()
      ->check(CLI::IsMember({"ellipsoid", "blob", "tube", "uneven-blob", "dumbbell", "star", "hand"}));
  command->add_option("-o,--output", options->output, "mesh file (.ply, .obj, .glb)")->required();
  command->add_option("--detail", options->detail,
                      "subdivisions of the icosahedron (tube: 16 x detail segments; dumbbell: 100 x detail rings; star, hand: "
                      "16 x detail cells per axis, at least 48 and 32)")
      ->check(CLI::Range(0, 8))
      ->capture_default_str();
  const CLI::Validator positive(
      [](std::string& value) -> std::string {
        double x = 0;
        const auto [end, error] = std::from_chars(value.data(), value.data() + value.size(), x);
        if (error != std::errc{} || end != value.data() + value.size() || !(x > 0) || !std::isfinite(x)) {
          return "each semi-axis must be a positive number, got '" + value + "'";
        }
        return {};
      },
      "POSITIVE");
  command->add_option("--axes", options->axes, "ellipsoid semi-axes a b c (or a,b,c)")->delimiter(',')->type_size(1)->expected(3)->check(positive);
  command->add_option("--depth", options->depth, "blob: depth of the bumps and dents")->check(CLI::Range(0.0, 0.9))->capture_default_str();
  command->add_option("--seed", options->seed, "blob, uneven-blob: random seed")->capture_default_str();
  return {command, [options](std::ostream& out, std::ostream& err) { return runShape(*options, out, err); }};
}

Subcommand addRemesh(CLI::App& app) {
  struct Parsed {
    RemeshCommandOptions options;
    std::string lookup = "exact";
  };
  auto p = std::make_shared<Parsed>();
  RemeshCommandOptions& o = p->options;
  auto* command = app.add_subcommand("remesh", "Re-mesh a closed genus-0 triangle mesh onto the tetrahedral grid and write it as .mgrid");
  command->add_option("input", o.input, "mesh file (OBJ, PLY, STL, OFF, glTF 2, 3DS, Collada, ...)")->required();
  command->add_option("-o,--output", o.output, "the .mgrid file to write")->required();
  command->add_option("--level", o.level, "grid level")->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel))->capture_default_str();
  command->add_option("--report", o.report, "write a JSON report: sizes, seconds per stage, error, area uniformity");
  command->add_option("--export", o.exportMesh, "also write the re-meshed surface (.ply or .obj)");
  command->add_option("--lookup", p->lookup, "exact (spatial index on the sphere) or raster (the paper's, off-screen GL)")
      ->check(CLI::IsMember({"exact", "raster"}))
      ->capture_default_str();
  command->add_option("--fidelity", o.fidelity, "grid density: 0 uniform areas on the sphere .. 1 following the input's surface")
      ->check(CLI::Range(0.0, 1.0))
      ->capture_default_str();
  command->add_option("--samples", o.distanceSamples, "sample points per surface for the error figures")
      ->check(CLI::Range(std::size_t(100), std::size_t(10000000)))
      ->capture_default_str();
  command->add_flag("--compare-lookups", o.compareLookups,
                    "run both lookups (exact and raster) on the same map and report their times and largest difference");
  command->add_flag("!--no-progress", o.progress, "no progress bar (there is none when standard error is not a terminal)");
  return {command, [p](std::ostream& out, std::ostream& err) {
            RemeshCommandOptions options = p->options;
            options.lookup = p->lookup == "raster" ? LookupMethod::Raster : LookupMethod::Exact;
            return runRemesh(options, out, err);
          }};
}

Subcommand addSimulate(CLI::App& app) {
  auto options = std::make_shared<SimulateOptions>();
  auto* command = app.add_subcommand("simulate", "Run one scene on one peer (no sockets, no renderer) and print a JSON summary");
  command->add_option("scene", options->scene, "scene file (scenes/*.json)")->required()->check(CLI::ExistingFile);
  command->add_option("--seconds", options->seconds, "simulated time")->check(CLI::Range(0.0, 1e6))->capture_default_str();
  command->add_option("--level", options->level, "physics level (default: the scene's levels.physics)")
      ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel));
  command->add_option("--frame", options->frame, "seconds of simulated time between trace lines (default 1/60, or the scene's dt if longer)")
      ->check(CLI::Range(1e-6, 1e6));
  command->add_option("--trace", options->trace, "write JSON lines (t, method, steps, energy, max_abs_x) once per frame");
  command->add_option("--export", options->exportMesh, "write the deformed surface at the end (.ply, .obj)");
  command->add_flag("!--no-progress", options->progress, "no progress lines on standard error");
  return {command, [options](std::ostream& out, std::ostream& err) { return runSimulate(*options, out, err); }};
}

// --poke FACE,FORCE,ONSET,DURATION (repeatable).
bool parsePoke(const std::string& text, PokeSpec& poke) {
  std::istringstream in(text);
  char c1 = 0, c2 = 0, c3 = 0;
  long long face = -1;
  if (!(in >> face >> c1 >> poke.force >> c2 >> poke.onset >> c3 >> poke.duration) || c1 != ',' || c2 != ',' || c3 != ',') return false;
  in >> std::ws;
  if (!in.eof() || face < 0 || face > 0xffffffffLL) return false;
  poke.face = std::uint32_t(face);
  return true;
}

// What host and join share: the coordinator, UDP, pokes, time, faults.
void addPeerRunOptions(CLI::App* command, const std::shared_ptr<PeerRunOptions>& o, const std::shared_ptr<std::vector<std::string>>& pokes) {
  command->add_option("--coordinator", o->coordinator, "the coordinator, http://HOST:PORT")->required();
  command->add_option("--udp", o->udp, "this peer's UDP address, HOST:PORT (port 0: any free one)")->capture_default_str();
  command->add_option("--poke", *pokes, "FACE,FORCE,ONSET,DURATION: push face FACE of the physics grid with FORCE newtons from ONSET "
                                        "for DURATION seconds (repeatable; the first is this peer's point of interest)")
      ->check([](const std::string& text) {
        PokeSpec poke;
        return parsePoke(text, poke) ? std::string() : "expected FACE,FORCE,ONSET,DURATION, got " + text;
      });
  command->add_option("--seconds", o->seconds, "wall-clock seconds to run (default: until Ctrl-C or SIGTERM)")->check(CLI::Range(0.0, 1e7));
  command->add_option("--max-packet-rate", o->maxPacketRate,
                      "datagrams a second one sender address may send this peer; beyond, dropped undecoded and counted "
                      "(summary: rate_limited); 0: no limit")
      ->check(CLI::Range(0.0, 1e9))
      ->capture_default_str();
  command->add_option("--faults", o->faults, "a fault injector before the UDP socket: loss=0.1,dup=0.01,reorder=0.05,delay=50ms,jitter=20ms,seed=7");
  command->add_option("--state-out", o->stateOut, "at the end, write this peer's replica of the surface (x of every node), its owned "
                                                  "nodes and the replication's quantum as JSON (for tests)");
}

std::vector<PokeSpec> pokesOf(const std::vector<std::string>& texts) {
  std::vector<PokeSpec> out;
  for (const auto& text : texts) {
    PokeSpec poke;
    parsePoke(text, poke);  // checked when parsed
    out.push_back(poke);
  }
  return out;
}

Subcommand addHost(CLI::App& app) {
  auto options = std::make_shared<HostOptions>();
  auto run = std::make_shared<PeerRunOptions>();
  auto pokes = std::make_shared<std::vector<std::string>>();
  auto* command = app.add_subcommand("host", "Create a session on the coordinator from a scene, upload its geometry, join it as an "
                                             "actor and print the session id and owner token for the others");
  command->add_option("scene", options->scene, "scene file (scenes/*.json)")->required()->check(CLI::ExistingFile);
  command->add_option("--heartbeat", options->heartbeat, "the session's heartbeat timeout in seconds (default: the coordinator's)")
      ->check(CLI::Range(0.1, 3600.0));
  command->add_flag("--private", options->isPrivate,
                    "a private session: observers need the viewer token printed with the session id (viewer_token)");
  addPeerRunOptions(command, run, pokes);
  return {command, [options, run, pokes](std::ostream& out, std::ostream& err) {
            HostOptions o = *options;
            o.run = *run;
            o.run.pokes = pokesOf(*pokes);
            return runHost(o, out, err);
          }};
}

// A variable left unset in a compose file or a script gives --session= : say so, not "not found".
const CLI::Validator nonEmpty([](const std::string& text) { return text.empty() ? std::string("is empty") : std::string(); }, "TEXT");

Subcommand addJoin(CLI::App& app) {
  auto options = std::make_shared<JoinOptions>();
  auto run = std::make_shared<PeerRunOptions>();
  auto pokes = std::make_shared<std::vector<std::string>>();
  auto roleText = std::make_shared<std::string>("actor");
  auto* command = app.add_subcommand("join", "Join a session as an actor (simulates the tiles around its pokes) or a viewer (only "
                                             "receives), until --seconds or Ctrl-C; prints a JSON summary");
  command->add_option("--session", options->session,
                      "the session id the host printed (or POST /api/v1/sessions returned: a sphere scene's geometry is then made "
                      "and uploaded by the first peer to join)")
      ->required()
      ->check(nonEmpty);
  command->add_option("--token", options->token, "the session's owner token (the host printed it, or POST /api/v1/sessions returned it)")
      ->required()
      ->check(nonEmpty);
  command->add_option("--role", *roleText, "actor or viewer")->check(CLI::IsMember({"actor", "viewer"}))->capture_default_str();
  addPeerRunOptions(command, run, pokes);
  return {command, [options, run, pokes, roleText](std::ostream& out, std::ostream& err) {
            JoinOptions o = *options;
            o.run = *run;
            o.run.pokes = pokesOf(*pokes);
            o.run.role = *roleText == "viewer" ? protocol::PeerRole::Viewer : protocol::PeerRole::Actor;
            return runJoin(o, out, err);
          }};
}

}  // namespace

int runPeerCommand(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"membrane-peer: builds, subdivides, re-meshes and simulates a membrane surface, alone or shared with other "
               "peers over UDP (host, join); the benchmarks are membrane-bench's"};
  app.name("membrane-peer");
  app.require_subcommand(1);
  const std::vector<Subcommand> subcommands{addSphere(app), addShape(app), addRemesh(app), addSimulate(app), addHost(app), addJoin(app)};
  return runSubcommands(app, subcommands, argc, argv, out, err);
}

}  // namespace membrane::cli
