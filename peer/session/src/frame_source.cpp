#include "membrane/session/frame_source.hpp"

#include <algorithm>
#include <string>
#include <stdexcept>

#include "membrane/geometry/surface.hpp"
#include "membrane/protocol/tiles.hpp"
#include "membrane/render/surface_renderer.hpp"

namespace membrane::session {

FrameSource::FrameSource(const protocol::Scene& scene, const geometry::GridField& rest, FrameSourceOptions options)
    : scene_(scene), rest_(rest), normals_(geometry::vertexNormals(rest)), options_(options) {
  if (!(options_.maxFps > 0) || options_.framesInFlight < 1) throw std::invalid_argument("frames: maxFps > 0 and framesInFlight >= 1");
  bounds_ = std::make_unique<render::Bounds>(render::boundsOf(rest_));
  rendererOptions_ = std::make_unique<render::RendererOptions>();
  rendererOptions_->maxLevel = std::max(scene_.levels.render, rest_.level());
  rendererOptions_->corner = scene_.subdivision.corner;
  // Picking needs no GL: this renderer only casts rays (it never draws, so makes no context).
  caster_ = std::make_unique<render::SurfaceRenderer>(*bounds_, *rendererOptions_);
}

FrameSource::~FrameSource() = default;

void FrameSource::setViews(std::vector<Watched> views) {
  std::map<std::uint64_t, ViewState> next;
  for (const Watched& w : views) {
    const auto old = views_.find(w.id);
    next[w.id] = old != views_.end() && old->second.view == w.view ? old->second : ViewState{w.view, 0, {}, 0};
  }
  views_ = std::move(next);
  if (views_.empty()) {
    renderer_.reset();  // nobody watches: the GL context goes with it
  } else if (!renderer_) {
    renderer_ = std::make_unique<render::SurfaceRenderer>(*bounds_, *rendererOptions_);
    ++stats_.renderersMade;
  }
}

const std::vector<std::uint16_t>& FrameSource::ownersOf(const protocol::PartitionPlan& plan) {
  if (plan.version == ownersVersion_ && !owners_.empty()) return owners_;
  const protocol::TetraGrid& grid = rest_.grid();
  const protocol::TileTree tree(grid);
  // The plan's tiles (by code, from the first tile of the depth) to their actor's index + 1.
  const auto tiles = tree.tilesAtDepth(plan.tileDepth);
  std::vector<std::uint16_t> colour(tiles.size(), 0);
  for (std::size_t i = 0; i < tiles.size() && i < plan.owners.size(); ++i) {
    const auto actor = std::find(plan.actors.begin(), plan.actors.end(), plan.owners[i]);
    colour[i] = actor == plan.actors.end() ? 0 : std::uint16_t(1 + (actor - plan.actors.begin()));
  }
  const std::uint32_t first = tiles.front().code();
  owners_.assign(grid.gridNodeCount(), 0);
  for (std::size_t index = 0; index < grid.gridNodeCount(); ++index) {
    const std::uint32_t code = tree.ownerAt(plan.tileDepth, grid.distinctId(grid.node(index))).code() - first;
    if (code < colour.size()) owners_[index] = colour[code];
  }
  ownersVersion_ = plan.version;
  return owners_;
}

std::vector<std::vector<std::byte>> FrameSource::render(const SurfaceSnapshot& snapshot,
                                                        const std::function<std::uint64_t(std::uint64_t)>& taken,
                                                        Clock::time_point now) {
  std::vector<std::vector<std::byte>> out;
  if (!renderer_) return out;
  const auto interval = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(1 / options_.maxFps));
  std::optional<geometry::GridField> surface;  // made once for every view due
  for (auto& [id, state] : views_) {
    // A poke that starts acting is news: drawn at once, not at the next tick of the rate.
    const bool news = snapshot.pokes != state.pokes;
    if (state.frames > 0 && now - state.last < interval && !news) continue;
    const std::uint64_t waiting = state.frames - std::min(state.frames, taken(id));
    if (waiting >= options_.framesInFlight && now - state.last < options_.takenPatience) continue;
    if (!surface) surface = geometry::displacedAlongNormals(rest_, normals_, snapshot.x);
    std::optional<render::Tint> tint;
    if (state.view.tint && snapshot.plan && snapshot.plan->level == rest_.level()) {
      tint = render::Tint{rest_.level(), ownersOf(*snapshot.plan)};
    }
    const render::Frame frame = renderer_->render(*surface, state.view, tint);
    protocol::FrameMeta meta;
    meta.view = id;
    meta.frame = ++state.frames;
    meta.step = snapshot.step;
    meta.time = snapshot.time;
    meta.partitionVersion = snapshot.plan ? snapshot.plan->version : 0;
    meta.levelDrawn = frame.levelDrawn;
    meta.triangles = frame.triangles;
    meta.pokes = snapshot.pokes;
    meta.renderMs = frame.drawMs + frame.encodeMs;
    meta.viewSpec = state.view;
    out.push_back(protocol::encodeFrame(meta, frame.jpeg));
    state.last = now;
    state.pokes = snapshot.pokes;
    stats_.lastRenderMs = meta.renderMs;
    ++stats_.frames;
  }
  return out;
}

std::optional<protocol::Poke> FrameSource::pick(const SurfaceSnapshot& snapshot, const protocol::View& view, double x, double y,
                                                double forceNewtons, double radius, double durationSeconds, double onset) {
  const auto hit = caster_->pick(geometry::displacedAlongNormals(rest_, normals_, snapshot.x), view, x, y);
  if (!hit) return std::nullopt;
  // A poke pushes along the outward normal; a click presses in.
  protocol::Poke poke{hit->level, hit->face, hit->barycentric, -forceNewtons, radius, std::max(0.0, onset), durationSeconds};
  if (const auto fault = protocol::validate(poke, "pick")) throw std::invalid_argument(*fault);
  return poke;
}

}  // namespace membrane::session
