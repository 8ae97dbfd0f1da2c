// session::FrameSource: frames only for views watched (no view, no renderer, no GL context),
// paced by the rate and by what observers took, their metadata from the snapshot, the tint from
// the plan, and picks turned into pokes at the face under the pixel.
#include "membrane/session/frame_source.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "membrane/geometry/sphere.hpp"
#include "membrane/protocol/scene.hpp"
#include "membrane/render/jpeg.hpp"
#include "membrane/render/offscreen_context.hpp"
#include "two_actor_fixture.hpp"

namespace membrane::session {
namespace {

constexpr int kLevel = 5;
using Clock = FrameSource::Clock;

protocol::Scene sceneAt(int level) {
  protocol::Scene scene;
  scene.name = "frames";
  scene.levels = {level, level, level};
  scene.observe = true;
  return scene;
}

protocol::View smallView(double azimuth = 0, bool tint = false) {
  protocol::View v;
  v.width = 96;
  v.height = 64;
  v.tint = tint;
  v.camera.azimuth = azimuth;
  return v;
}

std::vector<protocol::FrameMeta> metas(const std::vector<std::vector<std::byte>>& frames) {
  std::vector<protocol::FrameMeta> out;
  for (const auto& f : frames) {
    const auto d = protocol::decodeFrame(f);
    EXPECT_TRUE(d.meta) << d.error;
    if (d.meta) out.push_back(*d.meta);
  }
  return out;
}

struct Fixture {
  geometry::GridField rest = geometry::spherePositions(kLevel);
  std::vector<double> x = std::vector<double>(rest.grid().distinctNodeCount(), 0.0);
  protocol::PartitionPlan plan = test_support::twoActorPlan(kLevel);
  SurfaceSnapshot snapshot() const { return {x, 42, 1.25, &plan, 0}; }
};

TEST(FrameSource, RendersOnlyWhileViewsAreWatched) {
  Fixture f;
  const std::uint64_t before = render::OffscreenContext::contextsCreated();
  FrameSource source(sceneAt(kLevel), f.rest);
  const auto none = [](std::uint64_t) { return std::uint64_t(0); };
  EXPECT_TRUE(source.render(f.snapshot(), none).empty());
  EXPECT_FALSE(source.rendering());
  EXPECT_EQ(render::OffscreenContext::contextsCreated(), before) << "no observer, no GL context";
  source.setViews({{7, smallView()}});
  EXPECT_TRUE(source.rendering());
  const auto frames = metas(source.render(f.snapshot(), none));
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_EQ(frames[0].view, 7u);
  EXPECT_EQ(frames[0].frame, 1u);
  EXPECT_EQ(frames[0].step, 42u);
  EXPECT_EQ(frames[0].time, 1.25);
  EXPECT_EQ(frames[0].partitionVersion, 1u);
  EXPECT_EQ(frames[0].viewSpec, smallView());
  EXPECT_EQ(render::OffscreenContext::contextsCreated(), before + 1);
  source.setViews({});
  EXPECT_FALSE(source.rendering()) << "the renderer goes with the last view";
  EXPECT_EQ(source.stats().renderersMade, 1u);
}

TEST(FrameSource, PacedByTheRateAndByWhatObserversTook) {
  Fixture f;
  FrameSourceOptions o;
  o.maxFps = 10;
  o.framesInFlight = 2;
  o.takenPatience = std::chrono::milliseconds(1000);
  FrameSource source(sceneAt(kLevel), f.rest, o);
  source.setViews({{1, smallView(0)}, {2, smallView(1)}});
  std::uint64_t taken = 0;
  const auto takenOf = [&](std::uint64_t) { return taken; };
  auto t = Clock::now();
  EXPECT_EQ(source.render(f.snapshot(), takenOf, t).size(), 2u) << "one frame of each view";
  EXPECT_EQ(source.render(f.snapshot(), takenOf, t + std::chrono::milliseconds(50)).size(), 0u) << "faster than 10 fps";
  EXPECT_EQ(source.render(f.snapshot(), takenOf, t + std::chrono::milliseconds(110)).size(), 2u);
  // Two of each in flight, none taken: nothing more until one is, or the patience runs out.
  EXPECT_EQ(source.render(f.snapshot(), takenOf, t + std::chrono::milliseconds(220)).size(), 0u);
  taken = 1;
  EXPECT_EQ(metas(source.render(f.snapshot(), takenOf, t + std::chrono::milliseconds(330))).at(0).frame, 3u);
  EXPECT_EQ(source.render(f.snapshot(), takenOf, t + std::chrono::milliseconds(440)).size(), 0u);
  EXPECT_EQ(source.render(f.snapshot(), takenOf, t + std::chrono::milliseconds(1400)).size(), 2u) << "patience: a lost message";
  // A poke starting to act is news: drawn at once, whatever the rate.
  taken = 10;
  SurfaceSnapshot poked = f.snapshot();
  poked.pokes = 1;
  EXPECT_EQ(metas(source.render(poked, takenOf, t + std::chrono::milliseconds(1410))).at(0).pokes, 1u);
}

TEST(FrameSource, TintAndDeformationChangeThePicture) {
  Fixture f;
  FrameSource source(sceneAt(kLevel), f.rest);
  const auto always = [](std::uint64_t) { return std::uint64_t(1000); };
  const auto pictureOf = [&](const protocol::View& view, const SurfaceSnapshot& s) {
    source.setViews({{1, view}});
    const auto frames = source.render(s, always, Clock::now() + std::chrono::hours(1));
    EXPECT_EQ(frames.size(), 1u);
    const auto d = protocol::decodeFrame(frames.at(0));
    return render::decodeJpeg(d.jpeg);
  };
  const render::RgbPicture plain = pictureOf(smallView(0.5), f.snapshot());
  const render::RgbPicture tinted = pictureOf(smallView(0.5, true), f.snapshot());
  EXPECT_LT(render::psnr(plain, tinted), 25) << "the partition overlay colours the tiles";
  // x along the normal: the sphere grows and its outline with it.
  std::fill(f.x.begin(), f.x.end(), 0.2);
  const render::RgbPicture grown = pictureOf(smallView(0.5), f.snapshot());
  EXPECT_LT(render::psnr(plain, grown), 30);
}

TEST(FrameSource, APickPokesTheFaceUnderThePixel) {
  Fixture f;
  FrameSource source(sceneAt(kLevel), f.rest);
  const protocol::View view = smallView();
  const auto poke = source.pick(f.snapshot(), view, 48, 32, 1.5, 0.1, 0.4, 2.0);
  ASSERT_TRUE(poke);
  EXPECT_FALSE(protocol::validate(*poke));
  EXPECT_EQ(poke->forceNewtons, -1.5) << "a click presses in";
  EXPECT_EQ(poke->onsetSeconds, 2.0);
  // The camera looks down -z from +z (azimuth 0, elevation 0.3): the face hit faces it.
  const protocol::TetraGrid grid(poke->level);
  const auto nodes = grid.faceNodes(poke->face);
  double centre[3] = {0, 0, 0};
  geometry::GridField atLevel = poke->level == kLevel ? f.rest : geometry::spherePositions(poke->level);
  for (const auto& n : nodes) {
    for (int k = 0; k < 3; ++k) centre[k] += atLevel.at(n)[k] / 3;
  }
  EXPECT_GT(centre[2], 0.8);
  EXPECT_FALSE(source.pick(f.snapshot(), view, 1, 1, 1, 0, 0.1, 0)) << "the corner shows no surface";
  EXPECT_THROW(source.pick(f.snapshot(), view, 96, 1, 1, 0, 0.1, 0), std::invalid_argument);
  EXPECT_FALSE(source.rendering()) << "picking makes no renderer";
}

}  // namespace
}  // namespace membrane::session
