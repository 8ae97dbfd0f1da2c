#pragma once
// FrameSource: frames on demand (issue 12, sections 1 and 2), the part of a peer that renders
// for observers. It is told the views observers watch (an empty list: nobody watches, and the
// renderer and its GL context go), and draws each from the peer's replica (rest + x along the
// rest normal, the physics level) as often as observers take them: a view is drawn at most
// maxFps times a second (but at once when a poke starts acting: news) and only while fewer than
// framesInFlight of its frames wait to be taken (or takenPatience passed without word, a lost
// message). It also turns a pick (a pixel of a
// view) into a Poke at the face under it.
//
// Built only with MEMBRANE_WITH_RENDER (it is peer/session's one use of peer/render).

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <vector>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/protocol/frame.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/poke.hpp"
#include "membrane/protocol/scene.hpp"

namespace membrane::render {
class SurfaceRenderer;
struct Bounds;
struct RendererOptions;
}

namespace membrane::session {

/// What a frame shows: the replica's state and what its metadata says of it.
struct SurfaceSnapshot {
  std::span<const double> x;  // per distinct node of the physics level, along the rest normal
  std::uint64_t step = 0;
  double time = 0;
  const protocol::PartitionPlan* plan = nullptr;  // the tint's owners; null: no tint possible
  std::uint64_t pokes = 0;
};

struct FrameSourceOptions {
  double maxFps = 30;
  std::uint64_t framesInFlight = 2;
  std::chrono::milliseconds takenPatience{1000};
};

struct FrameSourceStats {
  std::uint64_t frames = 0;         // rendered and handed out
  std::uint64_t renderersMade = 0;  // a renderer (and GL context) is made when views appear
  double lastRenderMs = 0;
};

class FrameSource {
 public:
  using Clock = std::chrono::steady_clock;
  /// rest: the surface at the scene's physics level. Makes nothing of GL.
  FrameSource(const protocol::Scene& scene, const geometry::GridField& rest, FrameSourceOptions options = {});
  ~FrameSource();
  FrameSource(const FrameSource&) = delete;
  FrameSource& operator=(const FrameSource&) = delete;

  struct Watched {
    std::uint64_t id = 0;
    protocol::View view;
  };
  /// The views watched now. None: the renderer goes (no observer, no GL context).
  void setViews(std::vector<Watched> views);
  bool rendering() const { return renderer_ != nullptr; }

  /// The frame messages (protocol::encodeFrame) due now; taken(view id) is the last frame of the
  /// view an observer took. runtime_error when drawing fails.
  std::vector<std::vector<std::byte>> render(const SurfaceSnapshot& snapshot,
                                             const std::function<std::uint64_t(std::uint64_t)>& taken,
                                             Clock::time_point now = Clock::now());

  /// The poke a click at pixel (x, y) of a view asks for: at the face of the level drawn under
  /// it, pushing inward (a positive force_n presses the surface in) from onset for duration;
  /// nullopt when the pixel shows no surface. invalid_argument for a pixel outside the view.
  std::optional<protocol::Poke> pick(const SurfaceSnapshot& snapshot, const protocol::View& view, double x, double y,
                                     double forceNewtons, double radius, double durationSeconds, double onset);

  const FrameSourceStats& stats() const { return stats_; }

 private:
  const std::vector<std::uint16_t>& ownersOf(const protocol::PartitionPlan& plan);

  protocol::Scene scene_;
  geometry::GridField rest_;
  geometry::GridField normals_;
  FrameSourceOptions options_;
  std::unique_ptr<render::Bounds> bounds_;                    // the rest surface's, once
  std::unique_ptr<render::RendererOptions> rendererOptions_;  // the scene's levels and corner rule
  std::unique_ptr<render::SurfaceRenderer> caster_;           // picks: rays only, no context
  std::unique_ptr<render::SurfaceRenderer> renderer_;         // frames: while views are watched
  struct ViewState {
    protocol::View view;
    std::uint64_t frames = 0;  // rendered
    Clock::time_point last{};
    std::uint64_t pokes = 0;   // acting in its last frame
  };
  std::map<std::uint64_t, ViewState> views_;
  std::uint64_t ownersVersion_ = 0;
  std::vector<std::uint16_t> owners_;
  FrameSourceStats stats_;
};

}  // namespace membrane::session
