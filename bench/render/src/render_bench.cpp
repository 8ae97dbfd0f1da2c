#include "membrane/bench/render_bench.hpp"

#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>

#include <nlohmann/json.hpp>

#include "membrane/geometry/sphere.hpp"
#include "membrane/render/jpeg.hpp"
#include "membrane/render/surface_renderer.hpp"

namespace membrane::bench {

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

// The unit sphere with three dents (depth 0.12, angular radius ~0.25 rad) and a wobble of
// 0.03 along its normal: what a poked membrane looks like, with detail finer than level 6.
geometry::GridField pokedSphere(int level) {
  geometry::GridField p = geometry::spherePositions(level);
  const double centres[3][3] = {{0.0, 0.6, 0.8}, {0.8, 0.0, 0.6}, {-0.5, 0.7, 0.5}};
  auto v = p.values();
  for (std::size_t i = 0; i < v.size(); i += 3) {
    const double x = v[i], y = v[i + 1], z = v[i + 2];
    double scale = 1 + 0.03 * std::sin(3 * x) * std::cos(2 * y + z);
    for (const auto& c : centres) {
      const double norm = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
      const double angle = std::acos(std::clamp((x * c[0] + y * c[1] + z * c[2]) / norm, -1.0, 1.0));
      scale -= 0.12 * std::exp(-(angle / 0.25) * (angle / 0.25));
    }
    v[i] *= scale;
    v[i + 1] *= scale;
    v[i + 2] *= scale;
  }
  return p;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}

std::optional<int> pinToOneCpu() {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  if (sched_getaffinity(0, sizeof allowed, &allowed) != 0) return std::nullopt;
  int chosen = -1;
  for (int c = CPU_SETSIZE - 1; c >= 0; --c) {
    if (CPU_ISSET(c, &allowed)) {
      chosen = c;  // the last allowed CPU: the first is where the OS puts most else
      break;
    }
  }
  if (chosen < 0) return std::nullopt;
  cpu_set_t one;
  CPU_ZERO(&one);
  CPU_SET(chosen, &one);
  if (sched_setaffinity(0, sizeof one, &one) != 0) return std::nullopt;
  return chosen;
}

struct Measured {
  render::Frame last;
  double medianMs = 0, p95Ms = 0, drawMs = 0, encodeMs = 0, bytes = 0;
  render::RgbPicture pixels;  // of the last frame, before JPEG
};

Measured measure(render::SurfaceRenderer& renderer, const geometry::GridField& surface, const protocol::View& view,
                 int frames) {
  Measured m;
  std::vector<double> total, draw, encode, bytes;
  for (int i = 0; i < 3 + frames; ++i) {
    const auto start = Clock::now();
    render::Frame frame = renderer.render(surface, view);
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    if (i >= 3) {
      total.push_back(ms);
      draw.push_back(frame.drawMs);
      encode.push_back(frame.encodeMs);
      bytes.push_back(double(frame.jpeg.size()));
    }
    m.last = std::move(frame);
  }
  m.medianMs = median(total);
  m.p95Ms = percentile(total, 0.95);
  m.drawMs = median(draw);
  m.encodeMs = median(encode);
  m.bytes = median(bytes);
  m.pixels = render::toRgb(render::RgbaImage{renderer.lastPixels(), view.width, view.height, renderer.lastStrideBytes(), true});
  return m;
}

double finitePsnr(double db) { return std::isfinite(db) ? db : 99.0; }

}  // namespace

void runRenderBench(const RenderBenchOptions& options, std::ostream& jsonLines, std::ostream* progress) {
  if (options.frames < 5) throw std::invalid_argument("--frames must be >= 5");
  for (const auto& [w, h] : options.sizes) {
    if (w < protocol::kMinFrameSide || w > protocol::kMaxFrameWidth || h < protocol::kMinFrameSide || h > protocol::kMaxFrameHeight) {
      throw std::invalid_argument("--sizes: " + std::to_string(w) + "x" + std::to_string(h) + " is outside 16x16 .. 1920x1080");
    }
  }
  // One core: llvmpipe's own threads off (read when its screen is made, at the first context),
  // and this process on one CPU.
  if (std::getenv("LP_NUM_THREADS") == nullptr) setenv("LP_NUM_THREADS", "0", 1);
  const std::string lpThreads = std::getenv("LP_NUM_THREADS");
  const std::optional<int> cpu = pinToOneCpu();
  if (progress) *progress << "render: LP_NUM_THREADS=" << lpThreads << ", pinned to CPU " << (cpu ? std::to_string(*cpu) : "none") << "\n";

  const geometry::GridField surface = pokedSphere(options.level);
  const render::Bounds bounds = render::boundsOf(surface);
  const std::uint64_t gridNodes = surface.grid().gridNodeCount();

  const auto renderer = [&](render::Shading shading, std::optional<int> level) {
    render::RendererOptions o;
    o.edgePixels = options.edgePixels;
    o.maxLevel = options.level;
    o.fixedLevel = level;
    o.shading = shading;
    return std::make_unique<render::SurfaceRenderer>(bounds, o);
  };
  const auto line = [&](const protocol::View& view, const char* shading, const char* choice, const Measured& m,
                        std::optional<double> psnrDb, double baselineFps) {
    const double fps = 1000 / m.medianMs;
    const render::RgbPicture decoded = render::decodeJpeg(m.last.jpeg);
    json out{{"bench", "render"},
             {"case", "frame"},
             {"width", view.width},
             {"height", view.height},
             {"shading", shading},
             {"choice", choice},
             {"edge_pixels", std::string(choice) == "screen" ? json(options.edgePixels) : json(nullptr)},
             {"grid_nodes", gridNodes},
             {"level_drawn", m.last.levelDrawn},
             {"drawn_triangles", m.last.triangles},
             {"frames", options.frames},
             {"fps", fps},
             {"median_ms", m.medianMs},
             {"p95_ms", m.p95Ms},
             {"draw_ms", m.drawMs},
             {"encode_ms", m.encodeMs},
             {"psnr_db", psnrDb ? json(finitePsnr(*psnrDb)) : json(nullptr)},
             {"jpeg_psnr_db", finitePsnr(render::psnr(decoded, m.pixels))},
             {"bytes_per_frame", m.bytes},
             {"quality", view.quality},
             {"lp_num_threads", lpThreads},
             {"pinned_cpu", cpu ? json(*cpu) : json(nullptr)},
             {"baseline_fps", baselineFps},
             {"speedup_vs_baseline", fps / baselineFps},
             {"image", nullptr}};
    if (!options.images.empty()) {
      std::filesystem::create_directories(options.images);
      const auto file = options.images / (std::to_string(view.width) + "x" + std::to_string(view.height) + "-" + shading + "-" +
                                          choice + "-l" + std::to_string(m.last.levelDrawn) + ".jpg");
      std::ofstream jpeg(file, std::ios::binary);
      jpeg.write(reinterpret_cast<const char*>(m.last.jpeg.data()), std::streamsize(m.last.jpeg.size()));
      if (!jpeg) throw std::runtime_error(file.string() + ": cannot write");
      out["image"] = file.string();
    }
    if (std::string(choice) == "screen" && std::string(shading) == "phong") {
      const bool vga = view.width == 640 && view.height == 480, hd = view.width == 1280 && view.height == 720;
      if (vga || hd) {
        const double fpsTarget = vga ? 30 : 15;
        out["targets"] = {{"fps_ge", fpsTarget}, {"psnr_db_ge", 40},
                          {"met", fps >= fpsTarget && psnrDb && *psnrDb >= 40}};
      }
    }
    jsonLines << out.dump() << '\n' << std::flush;
    if (progress) {
      *progress << "render: " << view.width << "x" << view.height << " " << shading << " " << choice << " level "
                << m.last.levelDrawn << ": " << fps << " fps, psnr " << (psnrDb ? finitePsnr(*psnrDb) : 0) << " dB, "
                << m.bytes << " bytes\n";
    }
  };

  for (const auto& [w, h] : options.sizes) {
    protocol::View view;
    view.width = w;
    view.height = h;
    view.quality = options.quality;
    // The reference: the full level, Phong. The peer: the full level, Gouraud.
    auto full = renderer(render::Shading::Phong, options.level);
    const Measured reference = measure(*full, surface, view, options.frames);
    full.reset();
    auto gouraud = renderer(render::Shading::Gouraud, options.level);
    const Measured baseline = measure(*gouraud, surface, view, options.frames);
    gouraud.reset();
    const double baselineFps = 1000 / baseline.medianMs;
    line(view, "gouraud", "fixed", baseline, render::psnr(baseline.pixels, reference.pixels), baselineFps);
    line(view, "phong", "fixed", reference, std::nullopt, baselineFps);
    auto chosen = renderer(render::Shading::Phong, std::nullopt);
    const Measured screen = measure(*chosen, surface, view, options.frames);
    line(view, "phong", "screen", screen, render::psnr(screen.pixels, reference.pixels), baselineFps);
    if (w == options.sizes.front().first && h == options.sizes.front().second) {  // the knob's sweep, at the first size
      for (const int level : options.sweepLevels) {
        if (level == options.level || level > options.level) continue;
        auto fixed = renderer(render::Shading::Phong, level);
        const Measured m = measure(*fixed, surface, view, options.frames);
        line(view, "phong", "fixed", m, render::psnr(m.pixels, reference.pixels), baselineFps);
      }
    }
  }
}

}  // namespace membrane::bench
