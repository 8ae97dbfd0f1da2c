#include "membrane/protocol/scene.hpp"

#include <algorithm>
#include <array>
#include <fstream>
#include <limits>
#include <sstream>

#include "membrane/protocol/json_fields.hpp"

namespace membrane::protocol {
namespace {

using json_fields::ObjectReader;
using nlohmann::json;

constexpr std::array<std::string_view, 2> kCornerNames = {"zorin", "paper"};
constexpr std::array<std::string_view, 12> kMethodNames = {"rkf45",          "rkf54",          "dopri5",
                                                           "rk4",            "symplectic_euler", "stormer_verlet",
                                                           "verlet4",        "nystrom4",       "implicit_euler",
                                                           "implicit_trapezoid", "implicit_bdf2", "auto"};
constexpr std::array<std::string_view, 2> kStiffNames = {"auto", "off"};
constexpr std::array<std::string_view, 2> kRoleNames = {"actor", "viewer"};
constexpr std::array<std::string_view, 2> kCouplingNames = {"loose", "lockstep"};
constexpr std::array<std::string_view, 2> kEncodingNames = {"raw", "quantised"};

template <typename Enum, std::size_t Size>
Enum readEnum(const json& value, const std::string& path, std::string_view what,
              const std::array<std::string_view, Size>& names) {
  return Enum(json_fields::readChoice(value, path, what, std::vector<std::string_view>(names.begin(), names.end())));
}

int readLevel(const json& value, const std::string& path) {
  return int(json_fields::readInteger(value, path, kMinLevel, kMaxLevel));
}

double readPositive(const json& value, const std::string& path) { return json_fields::readPositive(value, path, true); }
double readNonNegative(const json& value, const std::string& path) { return json_fields::readPositive(value, path, false); }

/// If the object has the field, into = read(value, its path); else into keeps its default.
template <typename T, typename Read>
void readOptional(ObjectReader& object, std::string_view key, T& into, Read read) {
  if (const json* value = object.optional(key)) into = read(*value, object.pathOf(key));
}

SceneGeometry parseGeometry(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  SceneGeometry geometry;
  geometry.source = json_fields::readString(object.required("source"), object.pathOf("source"), false);
  geometry.level = readLevel(object.required("level"), object.pathOf("level"));
  readOptional(object, "sphere_base_level", geometry.sphereBaseLevel, readLevel);
  object.finish();
  if (geometry.sphereBaseLevel && !geometry.isSphere()) {
    json_fields::fieldError(object.pathOf("sphere_base_level"), "only for the source \"sphere\", not \"" + geometry.source + "\"");
  }
  if (geometry.sphereBaseLevel && *geometry.sphereBaseLevel > geometry.level) {
    json_fields::fieldError(object.pathOf("sphere_base_level"), std::to_string(*geometry.sphereBaseLevel) +
                                                                    " is above geometry.level (" + std::to_string(geometry.level) + ")");
  }
  return geometry;
}

SceneLevels parseLevels(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  SceneLevels levels;
  levels.physics = readLevel(object.required("physics"), object.pathOf("physics"));
  levels.network = levels.physics;
  levels.render = levels.physics;
  readOptional(object, "network", levels.network, readLevel);
  readOptional(object, "render", levels.render, readLevel);
  object.finish();
  return levels;
}

SubdivisionSettings parseSubdivision(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  SubdivisionSettings subdivision;
  readOptional(object, "corner", subdivision.corner, [](const json& field, const std::string& fieldPath) {
    return readEnum<CornerRule>(field, fieldPath, "corner rule", kCornerNames);
  });
  object.finish();
  return subdivision;
}

Material parseMaterial(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  Material material;
  readOptional(object, "tension", material.tension, readPositive);
  readOptional(object, "density", material.density, readPositive);
  readOptional(object, "damping", material.damping, readNonNegative);
  readOptional(object, "foundation", material.foundation, readNonNegative);
  object.finish();
  return material;
}

IntegratorSettings parseIntegrator(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  IntegratorSettings integrator;
  readOptional(object, "method", integrator.method, [](const json& field, const std::string& fieldPath) {
    return readEnum<IntegratorMethod>(field, fieldPath, "method", kMethodNames);
  });
  readOptional(object, "tolerance", integrator.tolerance, readPositive);
  readOptional(object, "abs_tolerance", integrator.absTolerance, readPositive);
  readOptional(object, "rel_tolerance", integrator.relTolerance, readPositive);
  readOptional(object, "min_step", integrator.minStep, readPositive);
  readOptional(object, "max_step", integrator.maxStep, readPositive);
  readOptional(object, "dt", integrator.dt, readPositive);
  readOptional(object, "stiff", integrator.stiff, [](const json& field, const std::string& fieldPath) {
    return readEnum<StiffnessDetection>(field, fieldPath, "stiffness setting", kStiffNames);
  });
  readOptional(object, "stiffness_update_steps", integrator.stiffnessUpdateSteps, [](const json& field, const std::string& fieldPath) {
    return int(json_fields::readInteger(field, fieldPath, 0, std::numeric_limits<int>::max()));
  });
  object.finish();
  if (integrator.minStep > integrator.maxStep) {
    json_fields::fieldError(object.pathOf("min_step"), json_fields::formatNumber(integrator.minStep) + " s is above max_step (" +
                                                           json_fields::formatNumber(integrator.maxStep) + " s)");
  }
  return integrator;
}

std::vector<Poke> parsePokes(const json& value, const std::string& path) {
  const json& array = json_fields::readArray(value, path);
  std::vector<Poke> pokes;
  pokes.reserve(array.size());
  for (std::size_t i = 0; i < array.size(); ++i) pokes.push_back(pokeFromJson(array[i], json_fields::indexPath(path, i)));
  return pokes;
}

PeerSettings parsePeers(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  PeerSettings peers;
  readOptional(object, "expected", peers.expected, [](const json& field, const std::string& fieldPath) {
    return int(json_fields::readInteger(field, fieldPath, 1, std::numeric_limits<int>::max()));
  });
  if (const json* v = object.optional("roles")) {
    const std::string rolesPath = object.pathOf("roles");
    const json& roles = json_fields::readArray(*v, rolesPath);
    for (std::size_t i = 0; i < roles.size(); ++i) {
      peers.roles.push_back(readEnum<PeerRole>(roles[i], json_fields::indexPath(rolesPath, i), "role", kRoleNames));
    }
    if (peers.roles.size() != std::size_t(peers.expected)) {
      json_fields::fieldError(rolesPath, std::to_string(peers.roles.size()) + " roles for " +
                                        std::to_string(peers.expected) + " expected peers (give one role per peer)");
    }
  }
  const bool namesViewer = std::find(peers.roles.begin(), peers.roles.end(), PeerRole::Viewer) != peers.roles.end();
  peers.renderer = namesViewer ? PeerRole::Viewer : PeerRole::Actor;
  if (const json* v = object.optional("renderer")) {
    const std::string path = object.pathOf("renderer");
    peers.renderer = readEnum<PeerRole>(*v, path, "role", kRoleNames);
    if (peers.renderer == PeerRole::Viewer && !peers.roles.empty() && !namesViewer) {
      json_fields::fieldError(path, "a viewer renders, but peers.roles names no viewer");
    }
  }
  object.finish();
  return peers;
}

NetworkSettings parseNetwork(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  NetworkSettings network;
  readOptional(object, "coupling", network.coupling, [](const json& field, const std::string& fieldPath) {
    return readEnum<Coupling>(field, fieldPath, "coupling", kCouplingNames);
  });
  readOptional(object, "replication_hz", network.replicationHz, [](const json& field, const std::string& fieldPath) {
    const double hz = json_fields::readPositive(field, fieldPath, true);
    if (hz > 1000) json_fields::fieldError(fieldPath, "must be at most 1000, got " + json_fields::formatNumber(hz));
    return hz;
  });
  readOptional(object, "encoding", network.encoding, [](const json& field, const std::string& fieldPath) {
    return readEnum<TileEncoding>(field, fieldPath, "encoding", kEncodingNames);
  });
  readOptional(object, "bits", network.bits, [](const json& field, const std::string& fieldPath) {
    return int(json_fields::readInteger(field, fieldPath, 1, 32));
  });
  readOptional(object, "delta", network.delta, json_fields::readBoolean);
  readOptional(object, "compress", network.compress, json_fields::readBoolean);
  readOptional(object, "sleep_threshold", network.sleepThreshold, readNonNegative);
  object.finish();
  return network;
}

Scene parse(const json& value) {
  ObjectReader object(value, "scene");
  Scene scene;
  const auto readString = [](const json& field, const std::string& fieldPath) {
    return json_fields::readString(field, fieldPath);
  };
  scene.name = readString(object.required("name"), object.pathOf("name"));
  readOptional(object, "description", scene.description, readString);
  scene.geometry = parseGeometry(object.required("geometry"), object.pathOf("geometry"));
  scene.levels = parseLevels(object.required("levels"), object.pathOf("levels"));
  readOptional(object, "subdivision", scene.subdivision, parseSubdivision);
  readOptional(object, "material", scene.material, parseMaterial);
  readOptional(object, "integrator", scene.integrator, parseIntegrator);
  readOptional(object, "pokes", scene.pokes, parsePokes);
  readOptional(object, "peers", scene.peers, parsePeers);
  readOptional(object, "network", scene.network, parseNetwork);
  readOptional(object, "observe", scene.observe, json_fields::readBoolean);
  object.finish();
  if (scene.network.coupling == Coupling::Lockstep) {
    if (!isFixedStepExplicit(scene.integrator.method)) {
      json_fields::fieldError("scene.network.coupling", "lockstep needs a fixed-step explicit method (rk4 or symplectic_euler), not " +
                                                            std::string(toString(scene.integrator.method)));
    }
    if (scene.integrator.stiffnessUpdateSteps != 0) {
      json_fields::fieldError("scene.network.coupling", "lockstep needs integrator.stiffness_update_steps 0 (K re-assembled from "
                                                        "stale ghosts would break the one-peer equality), got " +
                                                            std::to_string(scene.integrator.stiffnessUpdateSteps));
    }
  }
  return scene;
}

}  // namespace

std::string_view toString(IntegratorMethod method) { return kMethodNames.at(std::size_t(method)); }
std::string_view toString(StiffnessDetection stiff) { return kStiffNames.at(std::size_t(stiff)); }
std::string_view toString(PeerRole role) { return kRoleNames.at(std::size_t(role)); }
std::string_view toString(Coupling coupling) { return kCouplingNames.at(std::size_t(coupling)); }
std::string_view toString(TileEncoding encoding) { return kEncodingNames.at(std::size_t(encoding)); }

bool isFixedStepExplicit(IntegratorMethod method) { return lockstepGhostRings(method) > 0; }

int lockstepGhostRings(IntegratorMethod method) {
  switch (method) {
    case IntegratorMethod::Rk4: return 3;
    case IntegratorMethod::SymplecticEuler: return 1;
    default: return 0;
  }
}

Scene parseScene(const nlohmann::json& json) {
  try {
    return parse(json);
  } catch (const json_fields::FieldError& fault) {
    throw SceneError(fault);
  }
}

Scene loadScene(const std::filesystem::path& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw std::runtime_error(path.string() + ": is a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path.string() + ": cannot open for reading");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw std::runtime_error(path.string() + ": read failed");
  json document;
  try {
    document = json::parse(text.str());
  } catch (const json::exception& error) {  // parse_error, and out_of_range for a number past a double
    // nlohmann's message carries the line, column and the last token read.
    throw std::runtime_error(path.string() + ": not valid JSON: " + error.what());
  }
  try {
    return parseScene(document);
  } catch (const SceneError& fault) {
    throw SceneError(path, fault);
  }
}

nlohmann::json toJson(const Scene& scene) {
  json out;
  out["name"] = scene.name;
  if (scene.description) out["description"] = *scene.description;
  out["geometry"] = {{"source", scene.geometry.source}, {"level", scene.geometry.level}};
  if (scene.geometry.sphereBaseLevel) out["geometry"]["sphere_base_level"] = *scene.geometry.sphereBaseLevel;
  out["levels"] = {
      {"physics", scene.levels.physics}, {"network", scene.levels.network}, {"render", scene.levels.render}};
  out["subdivision"] = {{"corner", toString(scene.subdivision.corner)}};
  out["material"] = {{"tension", scene.material.tension},
                     {"density", scene.material.density},
                     {"damping", scene.material.damping},
                     {"foundation", scene.material.foundation}};
  json integrator = {{"method", toString(scene.integrator.method)},
                     {"tolerance", scene.integrator.tolerance},
                     {"min_step", scene.integrator.minStep},
                     {"max_step", scene.integrator.maxStep},
                     {"stiff", toString(scene.integrator.stiff)},
                     {"stiffness_update_steps", scene.integrator.stiffnessUpdateSteps}};
  if (scene.integrator.absTolerance) integrator["abs_tolerance"] = *scene.integrator.absTolerance;
  if (scene.integrator.relTolerance) integrator["rel_tolerance"] = *scene.integrator.relTolerance;
  if (scene.integrator.dt) integrator["dt"] = *scene.integrator.dt;
  out["integrator"] = std::move(integrator);
  json pokes = json::array();
  for (const Poke& poke : scene.pokes) pokes.push_back(toJson(poke));
  out["pokes"] = std::move(pokes);
  json peers = {{"expected", scene.peers.expected}, {"renderer", toString(scene.peers.renderer)}};
  if (!scene.peers.roles.empty()) {
    json roles = json::array();
    for (PeerRole role : scene.peers.roles) roles.push_back(toString(role));
    peers["roles"] = std::move(roles);
  }
  out["peers"] = std::move(peers);
  out["network"] = {{"coupling", toString(scene.network.coupling)},
                    {"replication_hz", scene.network.replicationHz},
                    {"encoding", toString(scene.network.encoding)},
                    {"bits", scene.network.bits},
                    {"delta", scene.network.delta},
                    {"compress", scene.network.compress},
                    {"sleep_threshold", scene.network.sleepThreshold}};
  out["observe"] = scene.observe;
  return out;
}

std::optional<std::filesystem::path> geometryPath(const Scene& scene, const std::filesystem::path& sceneFile) {
  if (scene.geometry.isSphere()) return std::nullopt;
  const std::filesystem::path source(scene.geometry.source);
  if (source.is_absolute()) return source;
  return sceneFile.parent_path() / source;
}

}  // namespace membrane::protocol
