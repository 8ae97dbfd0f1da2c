// peer/session: a scene's parts as the one-peer run and the benchmarks build them. Checked
// against the parts themselves (the sphere, the .mgrid reader, subdivision and restriction),
// bit for bit, and the scene's fields as the physics receives them.
#include "membrane/session/local_session.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <unistd.h>
#include <vector>

#include "membrane/geometry/butterfly.hpp"
#include "membrane/geometry/sphere.hpp"
#include "membrane/protocol/mgrid.hpp"

namespace membrane::session {
namespace {

const std::filesystem::path kSource = MEMBRANE_SOURCE_DIR;

std::filesystem::path temporary(const std::string& name) {
  return std::filesystem::temp_directory_path() / ("membrane-session-" + std::to_string(::getpid()) + "-" + name);
}

protocol::Scene sphereScene(int level, int physics, std::optional<int> base = std::nullopt) {
  nlohmann::json geometry{{"source", "sphere"}, {"level", level}};
  if (base) geometry["sphere_base_level"] = *base;
  return protocol::parseScene({{"name", "s"}, {"geometry", geometry}, {"levels", {{"physics", physics}}}});
}

bool sameValues(const geometry::GridField& a, const geometry::GridField& b) {
  return a.level() == b.level() && a.components() == b.components() &&
         std::equal(a.values().begin(), a.values().end(), b.values().begin(), b.values().end());
}

TEST(SceneGeometry, BuildsTheSphereTheSceneNames) {
  EXPECT_TRUE(sameValues(sceneGeometry(sphereScene(4, 4), "scene.json"), geometry::spherePositions(4)));
  EXPECT_TRUE(sameValues(sceneGeometry(sphereScene(5, 5, 2), "scene.json"), geometry::subdividedSpherePositions(5, 2)));
  EXPECT_FALSE(sameValues(geometry::spherePositions(5), geometry::subdividedSpherePositions(5, 2)));  // the cases differ
}

TEST(SceneGeometry, ReadsAnMgridBesideTheSceneAndChecksItsLevel) {
  const auto dir = temporary("mgrid");
  std::filesystem::create_directories(dir);
  const geometry::GridField sphere = geometry::spherePositions(3);
  protocol::writeMgrid(dir / "ball.mgrid", {3, std::vector<double>(sphere.values().begin(), sphere.values().end())});
  auto scene = [&](int level) {
    return protocol::parseScene(
        {{"name", "m"}, {"geometry", {{"source", "ball.mgrid"}, {"level", level}}}, {"levels", {{"physics", level}}}});
  };
  EXPECT_TRUE(sameValues(sceneGeometry(scene(3), dir / "scene.json"), sphere));  // relative to the scene's folder
  try {
    (void)sceneGeometry(scene(4), dir / "scene.json");
    ADD_FAILURE() << "a level-3 grid read as level 4";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ball.mgrid: the grid is level 3, the scene's geometry.level says 4"), std::string::npos)
        << e.what();
  }
  std::filesystem::remove_all(dir);
}

TEST(AtLevel, SubdividesUpRestrictsDownKeepsTheSame) {
  const geometry::GridField base = geometry::spherePositions(3);
  EXPECT_TRUE(sameValues(atLevel(base, 3, protocol::CornerRule::Zorin), base));
  EXPECT_TRUE(sameValues(atLevel(base, 5, protocol::CornerRule::Paper), geometry::subdivideTo(base, 5, protocol::CornerRule::Paper)));
  EXPECT_FALSE(sameValues(atLevel(base, 5, protocol::CornerRule::Paper), atLevel(base, 5, protocol::CornerRule::Zorin)));
  // Subdivision interpolates, so going up and back down is exact.
  EXPECT_TRUE(sameValues(atLevel(atLevel(base, 5, protocol::CornerRule::Zorin), 3, protocol::CornerRule::Zorin), base));
}

TEST(SceneTerms, MaterialAndIntegratorReachThePhysicsUnchanged) {
  const protocol::Scene scene = protocol::parseScene(
      {{"name", "t"},
       {"geometry", {{"source", "sphere"}, {"level", 3}}},
       {"levels", {{"physics", 3}}},
       {"material", {{"tension", 2.5}, {"density", 0.5}, {"damping", 0.125}, {"foundation", 3.0}}},
       {"integrator",
        {{"method", "implicit_bdf2"}, {"tolerance", 1e-5}, {"min_step", 1e-7}, {"max_step", 0.01}, {"stiff", "auto"},
         {"stiffness_update_steps", 7}}}});
  const physics::Material m = material(scene.material);
  EXPECT_EQ(m.tension, 2.5);
  EXPECT_EQ(m.density, 0.5);
  EXPECT_EQ(m.damping, 0.125);
  EXPECT_EQ(m.foundation, 3.0);
  const physics::SimulationSettings s = simulationSettings(scene.integrator);
  EXPECT_EQ(s.method, "implicit_bdf2");
  EXPECT_EQ(s.tolerances.absolute, scene.integrator.absolute());
  EXPECT_EQ(s.tolerances.relative, scene.integrator.relative());
  EXPECT_EQ(s.tolerances.minStep, scene.integrator.minStep);
  EXPECT_EQ(s.tolerances.maxStep, scene.integrator.maxStep);
  EXPECT_TRUE(s.stiffAuto);
  EXPECT_EQ(s.stiffnessUpdateSteps, 7);
  EXPECT_FALSE(s.dt.has_value());
}

TEST(LocalSession, SimulatesAtThePhysicsLevelOrTheOneAskedFor) {
  const auto file = kSource / "scenes/poked-sphere.json";
  LocalSession atScene(protocol::loadScene(file), file, {});
  EXPECT_EQ(atScene.level(), atScene.scene().levels.physics);
  const std::size_t n = atScene.level() == 6 ? 2 * 64 * 64 + 2 : 0;
  EXPECT_EQ(atScene.simulator().size(), n);

  std::vector<std::string> lines;
  LocalSession coarser(protocol::loadScene(file), file, {.level = 4, .log = [&](const std::string& l) { lines.push_back(l); }});
  EXPECT_EQ(coarser.level(), 4);
  EXPECT_TRUE(lines.empty()) << lines.front();  // a sphere is built, not re-meshed: nothing to say
  EXPECT_EQ(coarser.simulator().size(), std::size_t(2 * 16 * 16 + 2));
  EXPECT_GE(coarser.setupSeconds(), 0.0);
  const physics::RunReport report = coarser.simulator().advanceTo(0.05);
  EXPECT_EQ(report.outcome, physics::RunOutcome::Completed) << report.message;
  EXPECT_DOUBLE_EQ(coarser.simulator().state().t, 0.05);
  EXPECT_TRUE(std::any_of(coarser.simulator().state().x.begin(), coarser.simulator().state().x.end(),
                          [](double x) { return x != 0; }));  // the scene's first poke pushes from t = 0
}

TEST(LocalSession, RemeshesAMeshSceneAndSaysSo) {
  const auto dir = temporary("mesh");
  std::filesystem::create_directories(dir);
  // An octahedron: the smallest closed genus-0 mesh that is not a tetrahedron.
  std::ofstream(dir / "octahedron.obj") << "v 1 0 0\nv -1 0 0\nv 0 1 0\nv 0 -1 0\nv 0 0 1\nv 0 0 -1\n"
                                           "f 1 3 5\nf 3 2 5\nf 2 4 5\nf 4 1 5\nf 3 1 6\nf 2 3 6\nf 4 2 6\nf 1 4 6\n";
  const protocol::Scene scene = protocol::parseScene(
      {{"name", "o"}, {"geometry", {{"source", "octahedron.obj"}, {"level", 3}}}, {"levels", {{"physics", 4}}}});
  std::vector<std::string> lines;
  LocalSession local(scene, dir / "scene.json", {.level = std::nullopt, .log = [&](const std::string& l) { lines.push_back(l); }});
  EXPECT_EQ(local.level(), 4);
  EXPECT_EQ(local.simulator().size(), std::size_t(2 * 16 * 16 + 2));
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(lines.front().find("re-meshing"), std::string::npos) << lines.front();
  EXPECT_NE(lines.front().find("octahedron.obj"), std::string::npos) << lines.front();
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace membrane::session
