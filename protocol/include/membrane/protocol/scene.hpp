#pragma once
// Scenes (DESIGN.md, "Scenes"): a JSON file in scenes/ naming the geometry, the levels for
// physics, network and rendering, the material, the integrator, scripted pokes, the expected
// peers and whether anyone observes. scenes/scene.schema.json is the same contract as JSON
// Schema (checked in tests); parseScene validates in C++ and names the field path of the first
// fault: "scene.levels.physics: must be an integer from 1 to 11, got 14".
//
// Every object rejects unknown fields. Defaults (filled in by parseScene):
//   levels.network = levels.render = levels.physics; subdivision.corner = "zorin";
//   material: tension 1 N/m, density 1 kg/m^2, damping 0.1, foundation 0 (N/m^3);
//   integrator: method "rkf45", tolerance 1e-6 (abs_tolerance, rel_tolerance: the same),
//     min_step 1e-9 s, max_step 0.1 s, no dt, stiff "auto", stiffness_update_steps 0;
//   pokes: none; peers: expected 1, every peer an actor, renderer "viewer" when roles names
//     one, else "actor"; observe: false;
//   network: coupling "loose", replication_hz 30, encoding "quantised", bits 16, delta true,
//     compress true, sleep_threshold 0 (tiles never sleep).
// Beyond the schema, C++ also checks what JSON Schema cannot: each poke's face exists on its
// level and its barycentric weights sum to 1, peers.roles, when given, has one role per
// expected peer and a peer of peers.renderer's role, integrator.min_step <= integrator.max_step, and network.coupling "lockstep"
// only with a fixed-step explicit method (rk4, symplectic_euler) and stiffness_update_steps 0.

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "membrane/protocol/corner_rule.hpp"
#include "membrane/protocol/json_fields.hpp"
#include "membrane/protocol/poke.hpp"

namespace membrane::protocol {

/// A scene's fault: the field path as data (path(), "scene.material.tension") and what() starting
/// with it ("scene.material.tension: ..."); loadScene puts the file's path before it in what().
class SceneError : public json_fields::FieldError {
 public:
  explicit SceneError(const json_fields::FieldError& fault) : FieldError(fault.path(), fault.problem()) {}
  /// The same fault in a file: what() is "<file>: <path>: <problem>".
  SceneError(const std::filesystem::path& file, const json_fields::FieldError& fault)
      : FieldError(file.string() + ": " + fault.what(), fault.path(), fault.problem()) {}
};

enum class IntegratorMethod {
  Rkf45,
  Rkf54,
  Dopri5,
  Rk4,
  SymplecticEuler,
  StormerVerlet,
  Verlet4,
  Nystrom4,
  ImplicitEuler,
  ImplicitTrapezoid,
  ImplicitBdf2,
  Auto
};
/// Whether the integrator watches for stiffness and switches to an implicit method.
enum class StiffnessDetection { Auto, Off };
enum class PeerRole { Actor, Viewer };
/// How a peer's ghost nodes follow the other peers' tiles (DESIGN.md, "Tiles, partitions, packets").
enum class Coupling { Loose, Lockstep };
/// How tile states travel for replication (lockstep ghosts and hand-offs are always raw).
enum class TileEncoding { Raw, Quantised };

/// JSON spellings: "zorin", "rkf45", "symplectic_euler", "auto", "actor", ...
std::string_view toString(IntegratorMethod method);
std::string_view toString(StiffnessDetection stiff);
std::string_view toString(PeerRole role);
std::string_view toString(Coupling coupling);
std::string_view toString(TileEncoding encoding);

/// Whether a method may run in lockstep: fixed-step and explicit (rk4, symplectic_euler).
bool isFixedStepExplicit(IntegratorMethod method);
/// The ghost rings a lockstep step needs for the partitioned result to equal the one-peer one
/// bit for bit: symplectic_euler 1, rk4 3 (not one per stage, 4: x' = v is local, so only the
/// three accelerations after the first reach one ring further each; peer/session's region_test
/// shows 3 exact and 2 wrong); 0 for the methods that cannot run in lockstep.
int lockstepGhostRings(IntegratorMethod method);
/// Lockstep peers exchange ghosts every this many steps, with lockstepGhostRings times as many
/// rings: between exchanges the spoilt rings creep inward, ring by ring, and stop short of the
/// owned nodes. Every peer of a session must use the same: each computes the others' ghost
/// rings. 2 halves the datagrams a step for 3 more rings of redundant work (rk4: 6 rings, within
/// one planning tile of 8 cells; at level 8 the two actors' datagram time was a third of a step).
inline constexpr int kLockstepStepsPerExchange = 2;

inline constexpr std::string_view kSphereSource = "sphere";

struct SceneGeometry {
  /// "sphere", or the path of a mesh or .mgrid file relative to the scene file.
  std::string source;
  int level = 0;  // the level the geometry is built or re-meshed at
  /// The sphere only: absent, central projection at `level`; else central projection at this
  /// level, then subdivided with every node projected back onto the sphere after each level
  /// (1 <= sphere_base_level <= level).
  std::optional<int> sphereBaseLevel;
  bool isSphere() const { return source == kSphereSource; }
  friend bool operator==(const SceneGeometry&, const SceneGeometry&) = default;
};

struct SceneLevels {
  int physics = 0;
  int network = 0;
  int render = 0;
  friend bool operator==(const SceneLevels&, const SceneLevels&) = default;
};

struct SubdivisionSettings {
  CornerRule corner = CornerRule::Zorin;
  friend bool operator==(const SubdivisionSettings&, const SubdivisionSettings&) = default;
};

struct Material {
  double tension = 1;      // N/m, > 0
  double density = 1;      // kg/m^2, > 0
  double damping = 0.1;    // viscous damping, the coefficient of B (physics fixes its scaling), >= 0
  double foundation = 0;   // elastic foundation, stiffness per area, N/m^3, >= 0
  friend bool operator==(const Material&, const Material&) = default;
};

struct IntegratorSettings {
  IntegratorMethod method = IntegratorMethod::Rkf45;
  double tolerance = 1e-6;    // > 0, adaptive methods: both the absolute and relative one...
  std::optional<double> absTolerance;  // ...unless given apart (m and m/s), > 0
  std::optional<double> relTolerance;  // > 0
  double minStep = 1e-9;      // s, adaptive methods, > 0
  double maxStep = 0.1;       // s, >= min_step
  std::optional<double> dt;   // s, > 0, fixed-step methods (adaptive ones: the first step)
  StiffnessDetection stiff = StiffnessDetection::Auto;
  int stiffnessUpdateSteps = 0;  // re-assemble K from the deformed surface every k steps; 0 = never
  double absolute() const { return absTolerance.value_or(tolerance); }
  double relative() const { return relTolerance.value_or(tolerance); }
  friend bool operator==(const IntegratorSettings&, const IntegratorSettings&) = default;
};

struct PeerSettings {
  int expected = 1;              // >= 1
  std::vector<PeerRole> roles;   // empty: every peer an actor; else one role per expected peer
  // Who renders for observers when the scene is observed: the first peer of this role to open
  // the frame upload (the coordinator refuses the others' until it goes).
  // Default: a viewer when roles names one, else an actor (parseScene decides).
  PeerRole renderer = PeerRole::Actor;
  PeerRole roleOf(int peer) const { return roles.empty() ? PeerRole::Actor : roles.at(std::size_t(peer)); }
  friend bool operator==(const PeerSettings&, const PeerSettings&) = default;
};

/// The exchange between peers: what a multi-peer scene sends and how ghosts follow.
struct NetworkSettings {
  Coupling coupling = Coupling::Loose;
  double replicationHz = 30;          // tile states sent to every other peer per second, 0 < hz <= 1000
  TileEncoding encoding = TileEncoding::Quantised;
  int bits = 16;                      // quantised: values to bounding diagonal x 2^-bits, 1..32
  bool delta = true;                  // quantised: against the last state the receiver acknowledged
  bool compress = true;               // quantised: zstd, where it makes a packet smaller
  double sleepThreshold = 0;          // m and m/s: a tile whose x and v change less sleeps; 0 = never
  friend bool operator==(const NetworkSettings&, const NetworkSettings&) = default;
};

struct Scene {
  std::string name;
  std::optional<std::string> description;
  SceneGeometry geometry;
  SceneLevels levels;
  SubdivisionSettings subdivision;
  Material material;
  IntegratorSettings integrator;
  std::vector<Poke> pokes;
  PeerSettings peers;
  NetworkSettings network;
  bool observe = false;
  friend bool operator==(const Scene&, const Scene&) = default;
};

/// Validates and fills in the defaults; SceneError naming the field path of the first fault.
Scene parseScene(const nlohmann::json& json);

/// std::runtime_error "<path>: ..." when the file cannot be read or is not JSON (with the
/// parser's position); SceneError "<path>: scene.<field>: ..." when it is not a valid scene.
Scene loadScene(const std::filesystem::path& path);

/// Every field written out, defaults included: parseScene(toJson(scene)) == scene.
nlohmann::json toJson(const Scene& scene);

/// The geometry file a scene names, resolved against the scene file's folder; nullopt for the sphere.
std::optional<std::filesystem::path> geometryPath(const Scene& scene, const std::filesystem::path& sceneFile);

}  // namespace membrane::protocol
