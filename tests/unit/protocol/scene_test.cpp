// Scenes: the bundled scenes parse and round-trip, defaults are filled in, and every file of
// tests/data/scenes_invalid/<field path>--<fault>.json is rejected with an error at
// scene.<field path> (the schema check, check_scenes_schema.py, asks the same of the schema).
#include "membrane/protocol/scene.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

namespace membrane::protocol {
namespace {

using nlohmann::json;

const std::filesystem::path kSourceDir = MEMBRANE_SOURCE_DIR;

bool startsWith(const std::string& text, const std::string& prefix) { return text.rfind(prefix, 0) == 0; }

std::vector<std::filesystem::path> jsonFilesIn(const std::filesystem::path& dir, bool skipSchema = false) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir)) {
    const auto& path = entry.path();
    if (path.extension() != ".json") continue;
    if (skipSchema && path.filename() == "scene.schema.json") continue;
    files.push_back(path);
  }
  std::sort(files.begin(), files.end());
  return files;
}

json minimalScene() {
  return json::parse(R"({"name": "minimal", "geometry": {"source": "sphere", "level": 5}, "levels": {"physics": 4}})");
}

std::string sceneError(const json& j) {
  try {
    (void)parseScene(j);
  } catch (const SceneError& error) {
    return error.what();
  }
  ADD_FAILURE() << "accepted " << j.dump();
  return {};
}

// --- the bundled scenes -------------------------------------------------------------------

TEST(Scene, TheSphereSceneIsWhatItSays) {
  const Scene scene = loadScene(kSourceDir / "scenes" / "sphere.json");
  EXPECT_EQ(scene.name, "sphere");
  EXPECT_TRUE(scene.geometry.isSphere());
  EXPECT_EQ(scene.geometry.level, 6);
  EXPECT_EQ(scene.levels.physics, 6);
  EXPECT_EQ(scene.levels.network, 6);
  EXPECT_EQ(scene.levels.render, 9);
  EXPECT_TRUE(scene.pokes.empty());
  EXPECT_EQ(scene.peers.expected, 1);
  EXPECT_FALSE(scene.observe);
  EXPECT_EQ(geometryPath(scene, kSourceDir / "scenes" / "sphere.json"), std::nullopt);
}

TEST(Scene, ThePokedSphereHasTwoActorsPokesAndAnObserver) {
  const Scene scene = loadScene(kSourceDir / "scenes" / "poked-sphere.json");
  EXPECT_EQ(scene.peers.expected, 2);
  ASSERT_EQ(scene.peers.roles.size(), 2u);
  EXPECT_EQ(scene.peers.roleOf(0), PeerRole::Actor);
  EXPECT_EQ(scene.peers.roleOf(1), PeerRole::Actor);
  EXPECT_GE(scene.pokes.size(), 2u);
  for (const Poke& poke : scene.pokes) EXPECT_EQ(validate(poke), std::nullopt);
  EXPECT_TRUE(scene.observe);
  EXPECT_EQ(scene.peers.renderer, PeerRole::Actor) << "no viewer among the roles: an actor renders";
  EXPECT_EQ(loadScene(kSourceDir / "scenes" / "observed-sphere.json").peers.renderer, PeerRole::Viewer);
}

TEST(Scene, EveryBundledSceneParsesAndRoundTrips) {
  const auto files = jsonFilesIn(kSourceDir / "scenes", true);
  ASSERT_GE(files.size(), 2u);
  for (const auto& file : files) {
    SCOPED_TRACE(file.string());
    const Scene scene = loadScene(file);
    const json written = toJson(scene);
    EXPECT_EQ(parseScene(written), scene);
    EXPECT_EQ(parseScene(json::parse(written.dump())), scene);
    EXPECT_EQ(toJson(parseScene(written)), written);
  }
}

// --- defaults and round trips -------------------------------------------------------------

TEST(Scene, DefaultsAreFilledIn) {
  const Scene scene = parseScene(minimalScene());
  EXPECT_EQ(scene.name, "minimal");
  EXPECT_EQ(scene.description, std::nullopt);
  EXPECT_EQ(scene.levels.physics, 4);
  EXPECT_EQ(scene.levels.network, 4);
  EXPECT_EQ(scene.levels.render, 4);
  EXPECT_EQ(scene.subdivision.corner, CornerRule::Zorin);
  EXPECT_EQ(scene.material, Material{});
  EXPECT_EQ(scene.material.tension, 1);
  EXPECT_EQ(scene.material.density, 1);
  EXPECT_EQ(scene.material.damping, 0.1);
  EXPECT_EQ(scene.material.foundation, 0);
  EXPECT_EQ(scene.integrator.method, IntegratorMethod::Rkf45);
  EXPECT_EQ(scene.integrator.tolerance, 1e-6);
  EXPECT_EQ(scene.integrator.dt, std::nullopt);
  EXPECT_EQ(scene.integrator.stiff, StiffnessDetection::Auto);
  EXPECT_EQ(scene.integrator.absolute(), 1e-6);
  EXPECT_EQ(scene.integrator.relative(), 1e-6);
  EXPECT_EQ(scene.integrator.minStep, 1e-9);
  EXPECT_EQ(scene.integrator.maxStep, 0.1);
  EXPECT_EQ(scene.integrator.stiffnessUpdateSteps, 0);
  EXPECT_TRUE(scene.pokes.empty());
  EXPECT_EQ(scene.peers.expected, 1);
  EXPECT_TRUE(scene.peers.roles.empty());
  EXPECT_EQ(scene.peers.roleOf(0), PeerRole::Actor);
  EXPECT_EQ(scene.peers.renderer, PeerRole::Actor);
  EXPECT_FALSE(scene.observe);
  EXPECT_EQ(scene.network, NetworkSettings{});
  EXPECT_EQ(scene.network.coupling, Coupling::Loose);
  EXPECT_EQ(scene.network.replicationHz, 30);
  EXPECT_EQ(scene.network.encoding, TileEncoding::Quantised);
  EXPECT_EQ(scene.network.bits, 16);
  EXPECT_TRUE(scene.network.delta);
  EXPECT_TRUE(scene.network.compress);
  EXPECT_EQ(scene.network.sleepThreshold, 0);
}

TEST(Scene, EveryOptionRoundTrips) {
  const json full = json::parse(R"({
    "name": "full", "description": "every field set",
    "geometry": {"source": "meshes/bunny.ply", "level": 7},
    "levels": {"physics": 5, "network": 3, "render": 11},
    "subdivision": {"corner": "paper"},
    "material": {"tension": 2.5, "density": 0.25, "damping": 0, "foundation": 3},
    "integrator": {"method": "implicit_trapezoid", "tolerance": 1e-4, "abs_tolerance": 1e-7, "rel_tolerance": 1e-5,
                   "min_step": 1e-8, "max_step": 0.05, "dt": 0.002, "stiff": "off", "stiffness_update_steps": 10},
    "pokes": [{"level": 7, "face": 65535, "barycentric": [0, 0, 1], "force_n": -1,
               "radius_m": 0, "onset_s": 2, "duration_s": 3}],
    "peers": {"expected": 3, "roles": ["actor", "viewer", "actor"], "renderer": "actor"},
    "network": {"coupling": "loose", "replication_hz": 12.5, "encoding": "raw", "bits": 9, "delta": false,
                "compress": false, "sleep_threshold": 1e-5},
    "observe": true})");
  const Scene scene = parseScene(full);
  EXPECT_EQ(scene.subdivision.corner, CornerRule::Paper);
  EXPECT_EQ(scene.integrator.method, IntegratorMethod::ImplicitTrapezoid);
  EXPECT_EQ(scene.integrator.dt, 0.002);
  EXPECT_EQ(scene.integrator.stiff, StiffnessDetection::Off);
  EXPECT_EQ(scene.integrator.absolute(), 1e-7);
  EXPECT_EQ(scene.integrator.relative(), 1e-5);
  EXPECT_EQ(scene.integrator.stiffnessUpdateSteps, 10);
  EXPECT_EQ(scene.peers.roleOf(1), PeerRole::Viewer);
  EXPECT_EQ(scene.peers.renderer, PeerRole::Actor);
  EXPECT_EQ(scene.levels.render, 11);
  EXPECT_EQ(scene.network.replicationHz, 12.5);
  EXPECT_EQ(scene.network.encoding, TileEncoding::Raw);
  EXPECT_EQ(scene.network.bits, 9);
  EXPECT_FALSE(scene.network.delta);
  EXPECT_FALSE(scene.network.compress);
  EXPECT_EQ(scene.network.sleepThreshold, 1e-5);
  EXPECT_EQ(toJson(scene), full);
  EXPECT_EQ(parseScene(toJson(scene)), scene);
  EXPECT_EQ(geometryPath(scene, "/data/scenes/bunny.json"), std::filesystem::path("/data/scenes/meshes/bunny.ply"));
}

TEST(Scene, EveryIntegratorMethodIsSpelledAsInTheSchema) {
  const std::vector<std::pair<std::string, IntegratorMethod>> methods = {
      {"rkf45", IntegratorMethod::Rkf45},
      {"rkf54", IntegratorMethod::Rkf54},
      {"dopri5", IntegratorMethod::Dopri5},
      {"rk4", IntegratorMethod::Rk4},
      {"symplectic_euler", IntegratorMethod::SymplecticEuler},
      {"stormer_verlet", IntegratorMethod::StormerVerlet},
      {"verlet4", IntegratorMethod::Verlet4},
      {"nystrom4", IntegratorMethod::Nystrom4},
      {"implicit_euler", IntegratorMethod::ImplicitEuler},
      {"implicit_trapezoid", IntegratorMethod::ImplicitTrapezoid},
      {"implicit_bdf2", IntegratorMethod::ImplicitBdf2},
      {"auto", IntegratorMethod::Auto}};
  for (const auto& [name, method] : methods) {
    json j = minimalScene();
    j["integrator"] = {{"method", name}};
    EXPECT_EQ(parseScene(j).integrator.method, method) << name;
    EXPECT_EQ(toString(method), name);
  }
}

// --- messages -----------------------------------------------------------------------------

TEST(Scene, MessagesNameTheFieldAndTheValue) {
  json j = minimalScene();
  j["levels"]["physics"] = 14;
  EXPECT_EQ(sceneError(j), "scene.levels.physics: must be an integer from 1 to 11, got 14");

  j = minimalScene();
  j["integrator"] = {{"method", "rk5"}};
  EXPECT_EQ(sceneError(j),
            "scene.integrator.method: unknown method \"rk5\" (one of rkf45, rkf54, dopri5, rk4, symplectic_euler, "
            "stormer_verlet, verlet4, nystrom4, implicit_euler, implicit_trapezoid, implicit_bdf2, auto)");

  j = minimalScene();
  j["material"] = {{"bogus", 1}};
  EXPECT_TRUE(startsWith(sceneError(j), "scene.material.bogus: unknown field")) << sceneError(j);

  j = minimalScene();
  j["material"] = {{"tension", -1}};
  EXPECT_EQ(sceneError(j), "scene.material.tension: must be a number > 0, got -1");

  EXPECT_TRUE(startsWith(sceneError(json::array()), "scene: must be an object")) << sceneError(json::array());
}

TEST(Scene, CrossFieldRulesTheSchemaCannotExpressAreChecked) {
  json j = minimalScene();
  j["pokes"] = json::array(
      {{{"level", 2}, {"face", 64}, {"barycentric", {1, 0, 0}}, {"force_n", 1}, {"duration_s", 1}}});
  EXPECT_EQ(sceneError(j), "scene.pokes[0].face: 64 is not a face of the level-2 grid (0..63)");

  j["pokes"][0]["face"] = 63;
  j["pokes"][0]["barycentric"] = {0.5, 0.5, 0.5};
  EXPECT_TRUE(startsWith(sceneError(j), "scene.pokes[0].barycentric: ")) << sceneError(j);

  j = minimalScene();
  j["peers"] = {{"expected", 3}, {"roles", {"actor", "viewer"}}};
  EXPECT_TRUE(startsWith(sceneError(j), "scene.peers.roles: ")) << sceneError(j);

  j = minimalScene();
  j["peers"] = {{"expected", 2}, {"roles", {"actor", "actor"}}, {"renderer", "viewer"}};
  EXPECT_EQ(sceneError(j), "scene.peers.renderer: a viewer renders, but peers.roles names no viewer");
  j["peers"]["renderer"] = "observer";
  EXPECT_TRUE(startsWith(sceneError(j), "scene.peers.renderer: ")) << sceneError(j);

  j = minimalScene();
  j["geometry"]["sphere_base_level"] = j["geometry"]["level"].get<int>() + 1;
  EXPECT_TRUE(startsWith(sceneError(j), "scene.geometry.sphere_base_level: ")) << sceneError(j);

  j = minimalScene();
  j["integrator"] = {{"min_step", 0.5}, {"max_step", 0.1}};
  EXPECT_EQ(sceneError(j), "scene.integrator.min_step: 0.5 s is above max_step (0.1 s)");

  // Lockstep: fixed-step explicit methods only, and K never re-assembled from stale ghosts.
  j = minimalScene();
  j["network"] = {{"coupling", "lockstep"}};
  EXPECT_EQ(sceneError(j), "scene.network.coupling: lockstep needs a fixed-step explicit method (rk4 or symplectic_euler), not rkf45");
  j["integrator"] = {{"method", "implicit_euler"}};
  EXPECT_TRUE(startsWith(sceneError(j), "scene.network.coupling: lockstep needs a fixed-step explicit method")) << sceneError(j);
  j["integrator"] = {{"method", "rk4"}, {"stiffness_update_steps", 5}};
  EXPECT_TRUE(startsWith(sceneError(j), "scene.network.coupling: lockstep needs integrator.stiffness_update_steps 0")) << sceneError(j);
  for (const char* method : {"rk4", "symplectic_euler"}) {
    j["integrator"] = {{"method", method}};
    EXPECT_EQ(parseScene(j).network.coupling, Coupling::Lockstep) << method;
  }
}

TEST(Scene, LockstepGhostRingsAreWhatTheFixedStepMethodsNeed) {
  EXPECT_EQ(lockstepGhostRings(IntegratorMethod::Rk4), 3);
  EXPECT_EQ(lockstepGhostRings(IntegratorMethod::SymplecticEuler), 1);
  for (auto method : {IntegratorMethod::Rkf45, IntegratorMethod::Rkf54, IntegratorMethod::Dopri5, IntegratorMethod::ImplicitEuler,
                      IntegratorMethod::ImplicitTrapezoid, IntegratorMethod::ImplicitBdf2, IntegratorMethod::Auto}) {
    EXPECT_EQ(lockstepGhostRings(method), 0) << toString(method);
    EXPECT_FALSE(isFixedStepExplicit(method));
  }
}

// --- the invalid scenes, one fault each ---------------------------------------------------

std::vector<std::filesystem::path> invalidScenes() { return jsonFilesIn(kSourceDir / "tests/data/scenes_invalid"); }

/// "levels.physics--out-of-range.json" -> "scene.levels.physics".
std::string expectedFieldPath(const std::filesystem::path& file) {
  const std::string stem = file.stem().string();
  return "scene." + stem.substr(0, stem.find("--"));
}

TEST(InvalidScenes, ThereAreAtLeastTwelveAndEachNamesItsField) {
  const auto files = invalidScenes();
  EXPECT_GE(files.size(), 12u);
  for (const auto& file : files) EXPECT_NE(file.stem().string().find("--"), std::string::npos) << file;
}

class InvalidScene : public ::testing::TestWithParam<std::filesystem::path> {};

TEST_P(InvalidScene, IsRejectedAtTheFieldItsNameGives) {
  const std::filesystem::path& file = GetParam();
  std::ifstream in(file);
  ASSERT_TRUE(in) << file;
  const json document = json::parse(in);
  const std::string expected = expectedFieldPath(file);
  try {
    (void)parseScene(document);
    FAIL() << file.filename() << " was accepted";
  } catch (const SceneError& error) {
    EXPECT_TRUE(startsWith(error.what(), expected + ": ")) << "expected " << expected << ", got: " << error.what();
  }
  // loadScene reports the same fault after the file's path.
  try {
    (void)loadScene(file);
    FAIL() << file.filename() << " was loaded";
  } catch (const SceneError& error) {
    EXPECT_TRUE(startsWith(error.what(), file.string() + ": " + expected + ": ")) << error.what();
  }
}

std::string testNameOf(const ::testing::TestParamInfo<std::filesystem::path>& info) {
  std::string name = info.param.stem().string();
  for (char& ch : name) {
    const bool word = (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9');
    if (!word) ch = '_';
  }
  return name + "_" + std::to_string(info.index);
}

INSTANTIATE_TEST_SUITE_P(Files, InvalidScene, ::testing::ValuesIn(invalidScenes()), testNameOf);

// --- files ------------------------------------------------------------------------------

class SceneFile : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device entropy;
    dir_ = std::filesystem::temp_directory_path() /
           ("membrane-scene-test-" + std::to_string(entropy()) + "-" + std::to_string(entropy()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }
  std::filesystem::path write(const std::string& name, const std::string& text) {
    const auto path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }
  std::filesystem::path dir_;
};

TEST_F(SceneFile, AMissingFileIsARuntimeErrorNamingThePath) {
  const auto path = dir_ / "missing.json";
  try {
    (void)loadScene(path);
    FAIL() << "loaded a missing file";
  } catch (const SceneError& error) {
    FAIL() << "a missing file is not a content error: " << error.what();
  } catch (const std::runtime_error& error) {
    EXPECT_TRUE(startsWith(error.what(), path.string() + ": ")) << error.what();
  }
}

TEST_F(SceneFile, AJsonSyntaxErrorGivesThePathAndPosition) {
  const auto path = write("broken.json", "{\n  \"name\": \"broken\",\n  \"levels\": {\"physics\": 5,}\n}\n");
  try {
    (void)loadScene(path);
    FAIL() << "loaded broken JSON";
  } catch (const std::runtime_error& error) {
    const std::string message = error.what();
    EXPECT_TRUE(startsWith(message, path.string() + ": not valid JSON")) << message;
    EXPECT_NE(message.find("line 3"), std::string::npos) << message;
  }
}

TEST_F(SceneFile, AValidFileLoadsAndResolvesItsGeometryBesideIt) {
  const auto path = write("mesh.json", R"({"name": "m", "geometry": {"source": "bunny.mgrid", "level": 6},
                                          "levels": {"physics": 6}})");
  const Scene scene = loadScene(path);
  EXPECT_FALSE(scene.geometry.isSphere());
  EXPECT_EQ(geometryPath(scene, path), dir_ / "bunny.mgrid");
}

}  // namespace
}  // namespace membrane::protocol
