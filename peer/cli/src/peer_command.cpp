// membrane-peer host / join: one peer of a shared session (issue 11, section 1). The coordinator
// (control::CoordinatorClient, REST) creates the session or lets this peer join it; the control
// WebSocket (control::ControlChannel) brings re-plans and routed pokes; the tiles go peer to
// peer over UDP (session::NetworkSession). The loop follows the wall clock: simulated time is
// the time since the peer started, and a peer that cannot keep up says so.
//
// stdout: one JSON line when the session is hosted or joined ({"type":"joined",...}: session,
// owner token for the host, peer id, UDP endpoint), one summary line when the peer ends.
// stderr: a live status line on a terminal, plain log lines otherwise.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <cstdio>
#include <ostream>
#include <sstream>
#include <string>
#include <thread>

#include <nlohmann/json.hpp>

#include "membrane/cli/commands.hpp"
#include "membrane/control/control_channel.hpp"
#include "membrane/control/coordinator_client.hpp"
#include "membrane/net/fault_injector.hpp"
#include "membrane/net/udp_socket.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "membrane/protocol/packet.hpp"
#include "membrane/protocol/scene.hpp"
#include "membrane/session/local_session.hpp"
#include "membrane/session/network_session.hpp"
#ifdef MEMBRANE_WITH_RENDER
#include "membrane/control/frame_channel.hpp"
#include "membrane/render/offscreen_context.hpp"
#include "membrane/session/frame_source.hpp"
#endif

namespace membrane::cli {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

std::atomic<bool> stopRequested{false};
extern "C" void requestStop(int) { stopRequested = true; }

double wallSecondsSince(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

/// A setup fault the user can act on: one line, exit status 2.
struct BadInput : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::map<protocol::PeerId, net::UdpEndpoint> endpointsOf(const std::vector<control::PeerInfo>& peers, protocol::PeerId self,
                                                         std::ostream& err) {
  std::map<protocol::PeerId, net::UdpEndpoint> out;
  for (const auto& p : peers) {
    if (p.id == self) continue;
    if (const auto e = net::toUdpEndpoint(p.endpoint)) {
      out[p.id] = *e;
    } else {
      err << "peer: peer " << p.id << "'s endpoint " << p.endpointText << " is not a UDP address here; not sending to it\n";
    }
  }
  return out;
}

geometry::GridField surfaceFrom(const std::vector<std::byte>& bytes, const protocol::Scene& scene) {
  const auto decoded = protocol::decodeMgrid(bytes);
  if (!decoded) throw std::runtime_error("the session's geometry: " + decoded.error);
  geometry::GridField field(decoded.grid->level, 3);
  std::copy(decoded.grid->positions.begin(), decoded.grid->positions.end(), field.values().begin());
  return session::atLevel(std::move(field), scene.levels.physics, scene.subdivision.corner);
}

std::vector<std::byte> mgridBytes(const geometry::GridField& surface) {
  return protocol::encodeMgrid({surface.level(), std::vector<double>(surface.values().begin(), surface.values().end())});
}

struct Joined {
  std::string sessionId;
  std::string ownerToken;  // the host's only
  protocol::Scene scene;
  double heartbeatTimeout = 2;
  geometry::GridField rest{1, 3};
  control::JoinKit kit;
};

/// The command line's pokes on the scene's physics grid; invalid_argument naming the bad one.
std::vector<protocol::Poke> pokesOf(const PeerRunOptions& o, const protocol::Scene& scene) {
  std::vector<protocol::Poke> out;
  for (std::size_t i = 0; i < o.pokes.size(); ++i) {
    const PokeSpec& p = o.pokes[i];
    protocol::Poke poke{scene.levels.physics, p.face, {1.0 / 3, 1.0 / 3, 1.0 / 3}, p.force, 0.0, p.onset, p.duration};
    if (const auto fault = protocol::validate(poke, "--poke " + std::to_string(i + 1))) throw std::invalid_argument(*fault);
    out.push_back(poke);
  }
  return out;
}

// GL contexts this process made (none can be without rendering in the build).
std::uint64_t glContextsCreated() {
#ifdef MEMBRANE_WITH_RENDER
  return render::OffscreenContext::contextsCreated();
#else
  return 0;
#endif
}

std::unique_ptr<net::UdpSocket> bindUdp(const std::string& address) {
  try {
    return std::make_unique<net::UdpSocket>(address, "--udp");
  } catch (const std::runtime_error& e) {
    throw BadInput(e.what());
  }
}

int runPeer(const PeerRunOptions& o, Joined joined, control::CoordinatorClient& client, net::UdpSocket& socket,
            std::ostream& out, std::ostream& err) {
  const auto sessionNumber = protocol::sessionIdFromHex(joined.sessionId);
  const auto key = protocol::SessionKey::fromHex(joined.kit.sessionKey);
  if (!sessionNumber || !key) throw std::runtime_error("the coordinator's session id or key is not what a peer can use");
  session::Membership membership;
  membership.session = *sessionNumber;
  membership.self = joined.kit.self.id;
  membership.role = o.role;
  membership.peers = endpointsOf(joined.kit.peers, membership.self, err);
  membership.plan = joined.kit.partition;
  session::NetworkSession::Options options;
  for (const auto& p : joined.kit.peers) options.joiningRunningSession |= p.role == protocol::PeerRole::Actor;
  if (o.faults) options.faults = net::parseFaultConfig(*o.faults, "--faults");
  options.maxDatagramsPerSecond = o.maxPacketRate;
  options.log = [&](const std::string& line) { err << "peer " << membership.self << ": " << line << "\n"; };
  session::NetworkSession peer(joined.scene, joined.rest, *key, membership, socket, options);
  // This peer's pokes act here at once, and go to every other actor through the coordinator
  // (a poke's radius reaches their tiles too); the copy that comes back to this peer is skipped.
  std::vector<protocol::Poke> applied = pokesOf(o, joined.scene);
  const std::size_t ownPokes = applied.size();
  for (const auto& poke : applied) peer.addPoke(poke);
  if (o.role == protocol::PeerRole::Actor) {
    for (const auto& poke : applied) {
      try {
        client.postPoke(joined.sessionId, joined.kit.peerToken, poke);
      } catch (const std::exception& e) {
        err << "peer " << membership.self << ": a --poke was not shared with the other actors: " << e.what() << "\n";
      }
    }
  }

  control::ControlChannel control(o.coordinator, joined.sessionId, membership.self, joined.kit.peerToken);
  // Pokes this peer heard of, with the time each acts from here: frames say how many act in them.
  std::vector<double> pokeOnsets;
  for (const auto& poke : joined.scene.pokes) pokeOnsets.push_back(poke.onsetSeconds);
  for (const auto& poke : applied) pokeOnsets.push_back(poke.onsetSeconds);
  const auto pokesBy = [&](double t) { return std::uint64_t(std::count_if(pokeOnsets.begin(), pokeOnsets.end(), [t](double s) { return s <= t; })); };
#ifdef MEMBRANE_WITH_RENDER
  // A peer of the role an observed scene names (peers.renderer) offers to render for the
  // observers; the coordinator lets the first render, the next when it goes. The frame
  // connection says which views they watch (the renderer and its GL context exist only while
  // someone does).
  std::unique_ptr<control::FrameChannel> frames;
  std::unique_ptr<session::FrameSource> frameSource;
  if (joined.scene.observe && o.role == joined.scene.peers.renderer) {
    frames = std::make_unique<control::FrameChannel>(o.coordinator, joined.sessionId, membership.self, joined.kit.peerToken);
    frameSource = std::make_unique<session::FrameSource>(joined.scene, joined.rest);
  }
  const auto serveObservers = [&] {
    if (!frames) return;
    for (const auto& line : frames->takeProblems()) err << "peer " << membership.self << ": frames: " << line << "\n";
    if (auto views = frames->takeViews()) {
      std::vector<session::FrameSource::Watched> watched;
      for (const auto& v : *views) watched.push_back({v.id, v.view});
      const bool before = frameSource->rendering();
      frameSource->setViews(std::move(watched));
      if (before != frameSource->rendering()) {
        err << "peer " << membership.self << ": " << (frameSource->rendering() ? "observers watch: rendering" : "nobody watches: renderer closed") << "\n";
      }
    }
    const session::SurfaceSnapshot snapshot{peer.replica().x, peer.latestPeerStep().value_or(peer.step()), peer.time(),
                                            &peer.plan(), pokesBy(peer.time())};
    for (const auto& pick : frames->takePicks()) {
      try {
        const auto poke = frameSource->pick(snapshot, pick.view, pick.x, pick.y, pick.forceNewtons, pick.radius,
                                            pick.durationSeconds, 0);
        if (!poke) {
          err << "peer " << membership.self << ": pick " << pick.id << ": no surface under (" << pick.x << ", " << pick.y << ")\n";
          continue;
        }
        client.postPoke(joined.sessionId, joined.kit.peerToken, *poke);
        err << "peer " << membership.self << ": pick " << pick.id << ": poke at face " << poke->face << " of level " << poke->level << "\n";
      } catch (const std::exception& e) {
        err << "peer " << membership.self << ": pick " << pick.id << ": " << e.what() << "\n";
      }
    }
    for (auto& frame : frameSource->render(snapshot, [&](std::uint64_t view) { return frames->taken(view); })) {
      frames->sendFrame(std::move(frame));
    }
  };
#else
  const auto serveObservers = [] {};
#endif
  std::signal(SIGINT, requestStop);
  std::signal(SIGTERM, requestStop);

  // A loose actor joining a running session takes the session's clock from the others'
  // packets (up to a second), so scripted pokes and packet times agree.
  bool othersActing = false;
  for (const auto& p : joined.kit.peers) othersActing |= p.role == protocol::PeerRole::Actor;
  double offset = 0;
  if (othersActing && joined.scene.network.coupling == protocol::Coupling::Loose) {
    const auto until = Clock::now() + std::chrono::seconds(1);
    while (!peer.latestPeerTime() && Clock::now() < until) {
      socket.wait(std::chrono::milliseconds(5));
      peer.receive();
    }
    if (peer.latestPeerTime()) {
      offset = *peer.latestPeerTime();
      peer.startAt(offset);
      err << "peer " << membership.self << ": joining at the session's t = " << offset << " s\n";
    }
  } else if (othersActing && o.role == protocol::PeerRole::Actor && !peer.region().tiles.empty()) {
    // Lockstep: the hand-offs of this peer's tiles give it the session's step and time.
    try {
      peer.awaitJoin();
    } catch (const session::LockstepStalled& e) {
      throw std::runtime_error(std::string(e.what()) + " (was the coordinator's new plan delivered to the other actors?)");
    }
    offset = peer.time();
    err << "peer " << membership.self << ": joining at the session's step " << peer.step() << ", t = " << offset << " s\n";
  }

  const bool terminal = ::isatty(STDERR_FILENO);
  const auto start = Clock::now();
  auto lastHeartbeat = start, lastStatus = start;
  const double heartbeatEvery = std::max(0.05, joined.heartbeatTimeout / 4);
  std::uint64_t lastBytesIn = 0, lastBytesOut = 0;
  double lastStatusAt = 0;
  json ownedOverTime = json::array({{{"t", 0.0}, {"tiles", peer.region().tiles.size()}}});
  std::uint64_t stalls = 0;
  double behindMost = 0;
  bool refreshPeers = false;
  // What the coordinator's control channel brought: plans, pokes, who came and went. Taken
  // between steps, and while a lockstep actor waits for the others (which may be waiting for it
  // to hear of the same plan).
  const auto takeControl = [&] {
    for (auto& event : control.poll()) {
      switch (event.kind) {
        case control::ControlEvent::Kind::Hello:
        case control::ControlEvent::Kind::Partition:
          if (event.partition && event.partition->version != peer.plan().version) {
            // Know every actor of the new plan before handing tiles to it.
            bool unknown = false;
            for (const auto a : event.partition->actors) unknown |= a != membership.self && !peer.knows(a);
            if (unknown) {
              try {
                peer.setPeers(endpointsOf(client.listPeers(joined.sessionId), membership.self, err));
              } catch (const control::CoordinatorError& e) {
                err << "peer " << membership.self << ": cannot list the peers: " << e.what() << "\n";
              }
            }
            refreshPeers = true;
            peer.setPlan(*event.partition);  // lockstep: in force at the step the actors agree on
          }
          break;
        case control::ControlEvent::Kind::Poke:
          if (event.poke && std::find(applied.begin(), applied.end(), *event.poke) == applied.end()) {
            applied.push_back(*event.poke);
            peer.addPoke(*event.poke);  // past onsets act from now (loose) or from the agreed step (lockstep)
            pokeOnsets.push_back(std::max(event.poke->onsetSeconds, peer.time()));
          }
          break;
        case control::ControlEvent::Kind::SessionEvent: {
          const std::string type = event.json.value("type", "");
          if (type == "peer_joined" || type == "peer_left") refreshPeers = true;
          // A viewer gets no pokes to apply; the session's poke events say when one came.
          if (type == "poke" && o.role == protocol::PeerRole::Viewer && event.json.contains("poke")) {
            try {
              const auto poke = protocol::pokeFromJson(event.json["poke"]);
              pokeOnsets.push_back(std::max(poke.onsetSeconds, peer.time()));
            } catch (const std::exception&) {
              // Not a poke this peer can read: frames simply do not count it.
            }
          }
          break;
        }
        case control::ControlEvent::Kind::Error:
        case control::ControlEvent::Kind::Disconnected:
          err << "peer " << membership.self << ": coordinator: " << event.message << "\n";
          break;
        case control::ControlEvent::Kind::Dropped: break;
      }
    }
    if (refreshPeers) {
      try {
        peer.setPeers(endpointsOf(client.listPeers(joined.sessionId), membership.self, err));
        refreshPeers = false;
      } catch (const control::CoordinatorError& e) {
        err << "peer " << membership.self << ": cannot list the peers: " << e.what() << "\n";  // tried again next time
      }
    }
  };
  peer.setWaitHook(takeControl);
  std::uint64_t planInForce = peer.plan().version;
  while (!stopRequested) {
    const double wall = wallSecondsSince(start);
    if (o.seconds && wall >= *o.seconds) break;
    takeControl();
    try {
      peer.advanceTo(offset + wall);
    } catch (const session::LockstepStalled& stalled) {
      ++stalls;
      err << "peer " << membership.self << ": " << stalled.what() << "; waiting for a re-plan\n";
    }
    if (peer.plan().version != planInForce) {
      planInForce = peer.plan().version;
      ownedOverTime.push_back({{"t", peer.time()}, {"tiles", peer.region().tiles.size()}});
      err << "peer " << membership.self << ": partition " << planInForce << " at t = " << peer.time() << " s: "
          << peer.region().tiles.size() << " tiles of " << peer.plan().owners.size() << "\n";
    }
    serveObservers();
    behindMost = std::max(behindMost, offset + wall - peer.time());
    const auto now = Clock::now();
    const auto& c = peer.exchange().counters();
    if (std::chrono::duration<double>(now - lastHeartbeat).count() >= heartbeatEvery) {
      lastHeartbeat = now;
      json stats{{"steps", peer.stats().steps},
                 {"owned_tiles", peer.region().tiles.size()},
                 {"simulated_s", peer.time()},
                 {"behind_s", std::max(0.0, offset + wallSecondsSince(start) - peer.time())},
                 {"bytes_in", c.bytesReceived},
                 {"bytes_out", c.bytesSent},
                 {"dropped", c.droppedTotal()}};
      // The integrator's error estimate as running totals over the same steps: the page charts
      // their differences' ratio (the mean error norm of the steps in between). None from a
      // peer that integrates nothing or with a fixed step.
      if (const auto* simulator = peer.simulator(); simulator && simulator->adaptive()) {
        stats["error_sum"] = simulator->stats().errorNormSum;
      }
      control.sendHeartbeat(stats);
    }
    if (std::chrono::duration<double>(now - lastStatus).count() >= (terminal ? 0.5 : 5.0)) {
      const double span = wallSecondsSince(start) - lastStatusAt;
      const double mbpsIn = 8e-6 * double(c.bytesReceived - lastBytesIn) / span, mbpsOut = 8e-6 * double(c.bytesSent - lastBytesOut) / span;
      lastBytesIn = c.bytesReceived;
      lastBytesOut = c.bytesSent;
      lastStatusAt = wallSecondsSince(start);
      const double realtime = lastStatusAt > 0 ? (peer.time() - offset) / lastStatusAt : 0;
      char line[256];
      std::snprintf(line, sizeof line, "peer %u: t %.2f s, %llu steps, realtime %.2f%s, %zu tiles, in %.2f Mbit/s, out %.2f Mbit/s, dropped %llu",
                    unsigned(membership.self), peer.time(), static_cast<unsigned long long>(peer.stats().steps), realtime,
                    offset + wallSecondsSince(start) - peer.time() > 0.25 ? " (behind)" : "", peer.region().tiles.size(), mbpsIn, mbpsOut,
                    static_cast<unsigned long long>(c.droppedTotal()));
      err << (terminal ? "\r" : "") << line << (terminal ? "\033[K" : "\n") << std::flush;
      lastStatus = now;
    }
    socket.wait(std::chrono::milliseconds(1));
  }
  if (terminal) err << "\n";
  // The last state twice, 30 ms apart (acknowledgements read in between): nothing follows it,
  // and one datagram of it lost on a loaded machine would leave the others with the state before.
  peer.flush();
  for (const auto again = std::chrono::steady_clock::now() + std::chrono::milliseconds(30); std::chrono::steady_clock::now() < again;) {
    socket.wait(std::chrono::milliseconds(1));
    peer.receive();
  }
  peer.flush();
  try {
    client.leave(joined.sessionId, membership.self, joined.kit.peerToken);
  } catch (const control::CoordinatorError& e) {
    err << "peer " << membership.self << ": leaving: " << e.what() << "\n";
  }
  const auto& c = peer.exchange().counters();
  const double wall = wallSecondsSince(start);
  json summary = {{"type", "summary"},
                  {"session", joined.sessionId},
                  {"peer", membership.self},
                  {"role", protocol::toString(o.role)},
                  {"coupling", protocol::toString(joined.scene.network.coupling)},
                  {"wall_s", wall},
                  {"simulated_s", peer.time()},
                  {"started_at_s", offset},
                  {"realtime_factor", wall > 0 ? (peer.time() - offset) / wall : 0.0},
                  {"kept_up", behindMost < 0.25},
                  {"largest_lag_s", behindMost},
                  {"steps", peer.stats().steps},
                  {"owned_tiles", ownedOverTime},
                  {"replans", peer.stats().replans},
                  {"packets_in", c.datagramsReceived},
                  {"packets_out", c.datagramsSent},
                  {"bytes_in", c.bytesReceived},
                  {"bytes_out", c.bytesSent},
                  {"dropped", c.droppedTotal()},
                  {"strangers", c.strangers},
                  {"rate_limited", c.rateLimited},
                  {"replays", c.replays},
                  {"retransmissions", c.retransmissions},
                  {"lockstep_stalls", stalls},
                  {"handoffs", {{"out", peer.stats().handoffsOut},
                                {"in", peer.stats().handoffsIn},
                                {"timed_out", peer.stats().handoffTimeouts}}},  // timed out: resumed from the replica
                  // tiles resumed from the replica (their owner died or left) and the simulated time it cost
                  {"takeovers", {{"tiles", peer.stats().takeovers}, {"replica_age_s", peer.stats().takeoverAgeSeconds}}},
                  // its own --pokes, and those that came from REST or the other actors
                  {"pokes", {{"own", ownPokes}, {"from_others", applied.size() - ownPokes}}},
                  {"tiles_awake", peer.stats().meanAwakeFraction()},
                  {"largest_replica_error_m", c.largestSentError},
                  // GL contexts this process made (a raster-lookup remesh makes one; frames will): none for a sphere scene observed by nobody
                  {"gl_contexts", glContextsCreated()}};
#ifdef MEMBRANE_WITH_RENDER
  if (frameSource) summary["frames"] = {{"rendered", frameSource->stats().frames}, {"renderers_made", frameSource->stats().renderersMade}};
#endif
  if (peer.faults()) summary["faults_dropped"] = peer.faults()->counters().dropped;
  if (const auto* simulator = peer.simulator(); simulator && simulator->adaptive() && simulator->stats().acceptedSteps > 0) {
    // the integrator's error estimate over the tolerance (accepted when <= 1), over every step
    const auto& s = simulator->stats();
    summary["error_norm"] = {{"mean", s.errorNormSum / double(s.acceptedSteps)}, {"max", s.largestErrorNorm}};
  }
  if (o.stateOut) {
    std::ofstream file(*o.stateOut);
    file << json{{"peer", membership.self},
                 {"t", peer.time()},
                 {"owned", peer.region().owned.ids()},
                 {"x", peer.replica().x},
                 {"quantum", peer.exchange().quantum()},
                 {"partition_version", peer.plan().version}}
                .dump()
         << "\n";
    if (!file) throw std::runtime_error(o.stateOut->string() + ": cannot write");
  }
  out << summary.dump() << "\n";
  return kExitOk;
}

/// The coordinator's refusals at set-up are the user's to fix: one line, exit status 2.
template <class F>
auto setup(F&& f) {
  try {
    return f();
  } catch (const control::CoordinatorError& e) {
    throw BadInput(e.what());
  }
}

std::string endpointText(const net::UdpSocket& socket) {
  std::ostringstream s;
  const auto e = socket.localEndpoint();
  if (e.address().is_v6()) s << "[" << e.address().to_string() << "]:" << e.port();
  else s << e.address().to_string() << ":" << e.port();
  return s.str();
}

std::optional<control::PointOfInterest> interestOf(const PeerRunOptions& o, int level) {
  if (o.role != protocol::PeerRole::Actor || o.pokes.empty()) return std::nullopt;
  return control::PointOfInterest{level, o.pokes.front().face};
}

int guarded(const std::function<int()>& run, std::ostream& err) {
  try {
    return run();
  } catch (const BadInput& e) {
    err << "membrane-peer: " << e.what() << "\n";
    return kExitUsage;
  }
}

}  // namespace

int runHost(const HostOptions& o, std::ostream& out, std::ostream& err) {
  return guarded(
      [&] {
        protocol::Scene scene = protocol::loadScene(o.scene);  // SceneError: exit 2 through the dispatcher
        pokesOf(o.run, scene);  // checked before anything is created
        if (o.run.faults) net::parseFaultConfig(*o.run.faults, "--faults");
        err << "host: " << scene.name << ": building the surface\n";
        geometry::GridField surface = session::sceneGeometry(scene, o.scene, [&](const std::string& line) { err << "host: " << line << "\n"; });
        control::CoordinatorClient client(o.run.coordinator);
        std::ifstream text(o.scene);
        const json sceneJson = json::parse(text);
        const control::CreatedSession created = setup([&] { return client.createSession(sceneJson, o.heartbeat, o.isPrivate); });
        const std::string& id = created.session.id;
        setup([&] {
          client.uploadGeometry(id, created.ownerToken, mgridBytes(surface));
          return 0;
        });
        const std::unique_ptr<net::UdpSocket> socket = bindUdp(o.run.udp);
        Joined joined;
        joined.sessionId = id;
        joined.ownerToken = created.ownerToken;
        joined.scene = created.session.scene;
        joined.heartbeatTimeout = created.session.heartbeatTimeoutSeconds;
        joined.rest = session::atLevel(std::move(surface), joined.scene.levels.physics, joined.scene.subdivision.corner);
        joined.kit = setup([&] {
          return client.join(id, created.ownerToken,
                             {protocol::PeerRole::Actor, endpointText(*socket), interestOf(o.run, joined.scene.levels.physics)});
        });
        json line = {{"type", "joined"},
                     {"session", id},
                     {"owner_token", created.ownerToken},
                     {"peer", joined.kit.self.id},
                     {"udp", endpointText(*socket)}};
        if (created.viewerToken) line["viewer_token"] = *created.viewerToken;
        out << line.dump() << std::endl;
        err << "host: session " << id << "; others join with: membrane-peer join --coordinator " << o.run.coordinator << " --session "
            << id << " --token " << created.ownerToken << "\n";
        PeerRunOptions run = o.run;
        run.role = protocol::PeerRole::Actor;
        return runPeer(run, std::move(joined), client, *socket, out, err);
      },
      err);
}

/// A session created through REST has no geometry until someone uploads it. Where its scene's
/// geometry is the procedural sphere, the scene alone defines it: the joining peer makes it and
/// uploads it with the owner token (the bytes are the same whoever does it, so two peers joining
/// at once upload the same file twice). A file's geometry is its host's to re-mesh and upload.
std::vector<std::byte> uploadedSphere(control::CoordinatorClient& client, const JoinOptions& o, const protocol::Scene& scene,
                                      std::ostream& err) {
  if (!scene.geometry.isSphere()) {
    throw BadInput("session " + o.session + " has no geometry yet, and its scene's geometry is the file " + scene.geometry.source +
                   ": its host re-meshes and uploads it (membrane-peer host)");
  }
  err << "join: session " << o.session << " has no geometry yet; making its scene's level-" << scene.geometry.level
      << " sphere and uploading it\n";
  std::vector<std::byte> bytes = mgridBytes(session::sceneGeometry(scene, {}, {}));
  setup([&] {
    client.uploadGeometry(o.session, o.token, bytes);
    return 0;
  });
  return bytes;
}

int runJoin(const JoinOptions& o, std::ostream& out, std::ostream& err) {
  return guarded(
      [&] {
        control::CoordinatorClient client(o.run.coordinator);
        client.useReadToken(o.token);  // the owner's: it reads a private session too
        const control::SessionInfo info = setup([&] { return client.getSession(o.session); });
        pokesOf(o.run, info.scene);
        if (o.run.faults) net::parseFaultConfig(*o.run.faults, "--faults");
        Joined joined;
        joined.sessionId = o.session;
        joined.scene = info.scene;
        joined.heartbeatTimeout = info.heartbeatTimeoutSeconds;
        joined.rest = surfaceFrom(info.hasGeometry ? setup([&] { return client.downloadGeometry(o.session); })
                                                   : uploadedSphere(client, o, info.scene, err),
                                  info.scene);
        const std::unique_ptr<net::UdpSocket> socket = bindUdp(o.run.udp);
        joined.kit = setup([&] {
          return client.join(o.session, o.token, {o.run.role, endpointText(*socket), interestOf(o.run, joined.scene.levels.physics)});
        });
        out << json{{"type", "joined"}, {"session", o.session}, {"peer", joined.kit.self.id}, {"udp", endpointText(*socket)}}.dump()
            << std::endl;
        return runPeer(o.run, std::move(joined), client, *socket, out, err);
      },
      err);
}

}  // namespace membrane::cli
