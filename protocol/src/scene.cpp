#include "membrane/protocol/scene.hpp"

#include <array>
#include <fstream>
#include <limits>
#include <sstream>

#include "json_fields.hpp"

namespace membrane::protocol {
namespace {

using detail::ObjectReader;
using nlohmann::json;

constexpr std::array<std::string_view, 2> kCornerNames = {"zorin", "paper"};
constexpr std::array<std::string_view, 6> kMethodNames = {"rkf45",         "rk4",
                                                          "symplectic_euler", "implicit_euler",
                                                          "implicit_trapezoid", "auto"};
constexpr std::array<std::string_view, 2> kStiffNames = {"auto", "off"};
constexpr std::array<std::string_view, 2> kRoleNames = {"actor", "viewer"};

template <typename Enum, std::size_t Size>
Enum readEnum(const json& value, const std::string& path, std::string_view what,
              const std::array<std::string_view, Size>& names) {
  return Enum(detail::readChoice(value, path, what, std::vector<std::string_view>(names.begin(), names.end())));
}

int readLevel(const json& value, const std::string& path) {
  return int(detail::readInteger(value, path, kMinLevel, kMaxLevel));
}

SceneGeometry parseGeometry(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  SceneGeometry geometry;
  geometry.source = detail::readString(object.required("source"), object.pathOf("source"), false);
  geometry.level = readLevel(object.required("level"), object.pathOf("level"));
  object.finish();
  return geometry;
}

SceneLevels parseLevels(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  SceneLevels levels;
  levels.physics = readLevel(object.required("physics"), object.pathOf("physics"));
  levels.network = levels.physics;
  levels.render = levels.physics;
  if (const json* network = object.optional("network")) levels.network = readLevel(*network, object.pathOf("network"));
  if (const json* render = object.optional("render")) levels.render = readLevel(*render, object.pathOf("render"));
  object.finish();
  return levels;
}

SubdivisionSettings parseSubdivision(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  SubdivisionSettings subdivision;
  if (const json* corner = object.optional("corner")) {
    subdivision.corner = readEnum<CornerRule>(*corner, object.pathOf("corner"), "corner rule", kCornerNames);
  }
  object.finish();
  return subdivision;
}

Material parseMaterial(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  Material material;
  if (const json* v = object.optional("tension")) material.tension = detail::readPositive(*v, object.pathOf("tension"), true);
  if (const json* v = object.optional("density")) material.density = detail::readPositive(*v, object.pathOf("density"), true);
  if (const json* v = object.optional("damping")) material.damping = detail::readPositive(*v, object.pathOf("damping"), false);
  if (const json* v = object.optional("foundation")) {
    material.foundation = detail::readPositive(*v, object.pathOf("foundation"), false);
  }
  object.finish();
  return material;
}

IntegratorSettings parseIntegrator(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  IntegratorSettings integrator;
  if (const json* v = object.optional("method")) {
    integrator.method = readEnum<IntegratorMethod>(*v, object.pathOf("method"), "method", kMethodNames);
  }
  if (const json* v = object.optional("tolerance")) {
    integrator.tolerance = detail::readPositive(*v, object.pathOf("tolerance"), true);
  }
  if (const json* v = object.optional("dt")) integrator.dt = detail::readPositive(*v, object.pathOf("dt"), true);
  if (const json* v = object.optional("stiff")) {
    integrator.stiff = readEnum<StiffnessDetection>(*v, object.pathOf("stiff"), "stiffness setting", kStiffNames);
  }
  object.finish();
  return integrator;
}

std::vector<Poke> parsePokes(const json& value, const std::string& path) {
  const json& array = detail::readArray(value, path);
  std::vector<Poke> pokes;
  pokes.reserve(array.size());
  for (std::size_t i = 0; i < array.size(); ++i) pokes.push_back(pokeFromJson(array[i], detail::indexPath(path, i)));
  return pokes;
}

PeerSettings parsePeers(const json& value, const std::string& path) {
  ObjectReader object(value, path);
  PeerSettings peers;
  if (const json* v = object.optional("expected")) {
    peers.expected = int(detail::readInteger(*v, object.pathOf("expected"), 1, std::numeric_limits<int>::max()));
  }
  if (const json* v = object.optional("roles")) {
    const std::string rolesPath = object.pathOf("roles");
    const json& roles = detail::readArray(*v, rolesPath);
    for (std::size_t i = 0; i < roles.size(); ++i) {
      peers.roles.push_back(readEnum<PeerRole>(roles[i], detail::indexPath(rolesPath, i), "role", kRoleNames));
    }
    if (peers.roles.size() != std::size_t(peers.expected)) {
      detail::fieldError(rolesPath, std::to_string(peers.roles.size()) + " roles for " +
                                        std::to_string(peers.expected) + " expected peers (give one role per peer)");
    }
  }
  object.finish();
  return peers;
}

Scene parse(const json& value) {
  ObjectReader object(value, "scene");
  Scene scene;
  scene.name = detail::readString(object.required("name"), object.pathOf("name"));
  if (const json* v = object.optional("description")) scene.description = detail::readString(*v, object.pathOf("description"));
  scene.geometry = parseGeometry(object.required("geometry"), object.pathOf("geometry"));
  scene.levels = parseLevels(object.required("levels"), object.pathOf("levels"));
  if (const json* v = object.optional("subdivision")) scene.subdivision = parseSubdivision(*v, object.pathOf("subdivision"));
  if (const json* v = object.optional("material")) scene.material = parseMaterial(*v, object.pathOf("material"));
  if (const json* v = object.optional("integrator")) scene.integrator = parseIntegrator(*v, object.pathOf("integrator"));
  if (const json* v = object.optional("pokes")) scene.pokes = parsePokes(*v, object.pathOf("pokes"));
  if (const json* v = object.optional("peers")) scene.peers = parsePeers(*v, object.pathOf("peers"));
  if (const json* v = object.optional("observe")) scene.observe = detail::readBoolean(*v, object.pathOf("observe"));
  object.finish();
  return scene;
}

}  // namespace

std::string_view toString(CornerRule rule) { return kCornerNames.at(std::size_t(rule)); }
std::string_view toString(IntegratorMethod method) { return kMethodNames.at(std::size_t(method)); }
std::string_view toString(StiffnessDetection stiff) { return kStiffNames.at(std::size_t(stiff)); }
std::string_view toString(PeerRole role) { return kRoleNames.at(std::size_t(role)); }

Scene parseScene(const nlohmann::json& json) {
  try {
    return parse(json);
  } catch (const SceneError&) {
    throw;
  } catch (const std::invalid_argument& error) {
    throw SceneError(error.what());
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
  } catch (const json::parse_error& error) {
    // nlohmann's message carries the line, column and the last token read.
    throw std::runtime_error(path.string() + ": not valid JSON: " + error.what());
  }
  try {
    return parseScene(document);
  } catch (const SceneError& error) {
    throw SceneError(path.string() + ": " + error.what());
  }
}

nlohmann::json toJson(const Scene& scene) {
  json out;
  out["name"] = scene.name;
  if (scene.description) out["description"] = *scene.description;
  out["geometry"] = {{"source", scene.geometry.source}, {"level", scene.geometry.level}};
  out["levels"] = {{"physics", scene.levels.physics}, {"network", scene.levels.network}, {"render", scene.levels.render}};
  out["subdivision"] = {{"corner", toString(scene.subdivision.corner)}};
  out["material"] = {{"tension", scene.material.tension},
                     {"density", scene.material.density},
                     {"damping", scene.material.damping},
                     {"foundation", scene.material.foundation}};
  json integrator = {{"method", toString(scene.integrator.method)},
                     {"tolerance", scene.integrator.tolerance},
                     {"stiff", toString(scene.integrator.stiff)}};
  if (scene.integrator.dt) integrator["dt"] = *scene.integrator.dt;
  out["integrator"] = std::move(integrator);
  json pokes = json::array();
  for (const Poke& poke : scene.pokes) pokes.push_back(toJson(poke));
  out["pokes"] = std::move(pokes);
  json peers = {{"expected", scene.peers.expected}};
  if (!scene.peers.roles.empty()) {
    json roles = json::array();
    for (PeerRole role : scene.peers.roles) roles.push_back(toString(role));
    peers["roles"] = std::move(roles);
  }
  out["peers"] = std::move(peers);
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
