#include "membrane/session/network_session.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <set>
#include <stdexcept>
#include <string>

namespace membrane::session {
namespace {

using net::TileExchange;
using protocol::Field;

}  // namespace

double lockstepTarget(const physics::Simulator& simulator, double dt) {
  const double now = simulator.state().t;
  const double next = now + dt;
  const auto change = simulator.nextForceChange(now);
  return change && *change < next ? *change : next;
}

double boundingDiagonal(const geometry::GridField& surface) {
  std::array<double, 3> lo{}, hi{};
  lo.fill(std::numeric_limits<double>::infinity());
  hi.fill(-std::numeric_limits<double>::infinity());
  const auto& grid = surface.grid();
  for (std::size_t i = 0; i < grid.gridNodeCount(); ++i) {
    const double* p = surface.at(grid.node(i));
    for (int k = 0; k < 3; ++k) {
      lo[std::size_t(k)] = std::min(lo[std::size_t(k)], p[k]);
      hi[std::size_t(k)] = std::max(hi[std::size_t(k)], p[k]);
    }
  }
  double d2 = 0;
  for (int k = 0; k < 3; ++k) d2 += (hi[std::size_t(k)] - lo[std::size_t(k)]) * (hi[std::size_t(k)] - lo[std::size_t(k)]);
  return std::sqrt(d2);
}

NetworkSession::NetworkSession(const protocol::Scene& scene, const geometry::GridField& rest, const protocol::SessionKey& key,
                               Membership membership, net::UdpSocket& socket, Options options)
    : scene_(scene), tree_(rest.grid()), membership_(std::move(membership)), options_(std::move(options)), socket_(socket) {
  if (rest.components() != 3) throw std::invalid_argument("NetworkSession: the surface needs 3 components");
  const protocol::PartitionPlan& plan = membership_.plan;
  if (plan.level != rest.level()) {
    throw std::invalid_argument("NetworkSession: the partition is for level " + std::to_string(plan.level) +
                                ", the scene's physics level is " + std::to_string(rest.level()));
  }
  const bool lockstep = scene.network.coupling == protocol::Coupling::Lockstep;
  rings_ = lockstep ? protocol::lockstepGhostRings(scene.integrator.method) : 1;
  if (rings_ < 1) {
    throw std::invalid_argument("scene.network.coupling: lockstep needs rk4 or symplectic_euler, not " +
                                std::string(protocol::toString(scene.integrator.method)));
  }
  if (options_.lockstepStepsPerExchange < 1) {
    throw std::invalid_argument("NetworkSession: lockstepStepsPerExchange must be >= 1, got " +
                                std::to_string(options_.lockstepStepsPerExchange));
  }
  if (lockstep) rings_ *= options_.lockstepStepsPerExchange;
  if (options_.faults) faults_ = std::make_unique<net::FaultInjector>(socket_, *options_.faults);
  net::ExchangeSettings settings;
  settings.session = membership_.session;
  settings.self = membership_.self;
  settings.encoding = scene.network.encoding;
  settings.bits = scene.network.bits;
  settings.delta = scene.network.delta;
  settings.compress = scene.network.compress;
  settings.scale = boundingDiagonal(rest);
  settings.maxDatagramsPerSecond = options_.maxDatagramsPerSecond;
  exchange_ = std::make_unique<TileExchange>(socket_, tree_, plan.tileDepth, key, settings, faults_.get());
  exchange_->setPeers(membership_.peers);
  const std::size_t n = rest.grid().distinctNodeCount();
  if (membership_.role == protocol::PeerRole::Actor) {
    simulator_ = std::make_unique<physics::Simulator>(rest, material(scene.material), simulationSettings(scene.integrator), scene.pokes);
    // Loose ghosts are a replication interval old at worst: damp the interface for that delay
    // (MembraneModel::setInterfaceDelay), or the delayed coupling feeds the high modes.
    if (scene.network.coupling == protocol::Coupling::Loose) simulator_->setInterfaceDelay(kLooseInterfaceDelayIntervals / scene.network.replicationHz);
    if (options_.log) simulator_->log = options_.log;
    inboxX_.assign(n, 0.0);
    inboxV_.assign(n, 0.0);
    dt_ = simulator_->nextStep();
  } else {
    viewerReplica_ = {std::vector<double>(n, 0.0), std::vector<double>(n, 0.0), 0.0};
  }
  replan();
  // Joining a session where other actors simulate: the plan that gave this peer its tiles took
  // them from those actors, whose hand-offs are on their way (or never come, for tiles nobody
  // had). A lockstep joiner also takes its step and time from them (awaitJoin).
  const bool othersAct = std::any_of(plan.actors.begin(), plan.actors.end(), [&](protocol::PeerId a) { return a != membership_.self; });
  if (simulator_ && options_.joiningRunningSession && othersAct && !region_.tiles.empty()) {
    const auto now = std::chrono::steady_clock::now();
    for (const auto& tile : region_.tiles) awaiting_[tile.code()] = now;
    joining_ = lockstep;
    updateDomain();
  }
}

NetworkSession::~NetworkSession() = default;

void NetworkSession::setPeers(const std::map<protocol::PeerId, net::UdpEndpoint>& peers) {
  membership_.peers = peers;
  membership_.peers.erase(membership_.self);
  exchange_->setPeers(membership_.peers);
  replicationLists();  // the region, ghosts and sleep state do not depend on who listens where
}

void NetworkSession::setPlan(const protocol::PartitionPlan& plan) {
  if (plan.level != membership_.plan.level || plan.tileDepth != membership_.plan.tileDepth) {
    throw std::invalid_argument("NetworkSession::setPlan: a plan of level " + std::to_string(plan.level) + " depth " +
                                std::to_string(plan.tileDepth) + " for a session of level " + std::to_string(membership_.plan.level) +
                                " depth " + std::to_string(membership_.plan.tileDepth));
  }
  if (simulator_ && scene_.network.coupling == protocol::Coupling::Lockstep) {
    const std::uint64_t newest = upcoming_.empty() ? membership_.plan.version : upcoming_.back().plan.version;
    if (plan.version <= newest) return;  // told again (a reconnect's hello): queued or in force already
    upcoming_.push_back({plan, std::nullopt});
    proposeUpcoming();
    return;
  }
  const protocol::PartitionPlan before = membership_.plan;
  membership_.plan = plan;
  ++stats_.replans;
  replan();
  if (simulator_) handOver(before, ++handoffStep_);
  updateDomain();
}

void NetworkSession::proposeUpcoming() {
  if (upcoming_.empty() || upcoming_.front().proposal) return;
  Upcoming& next = upcoming_.front();
  next.proposal = proposalStep();
  sendProposal({protocol::ProposalSubject::plan, next.plan.version, *next.proposal, std::nullopt});
}

std::uint64_t NetworkSession::proposalStep() const {
  // Two exchanges after the next one: the others hear of it before they get there, mostly.
  const std::uint64_t every = std::uint64_t(options_.lockstepStepsPerExchange);
  return ((step_ + every - 1) / every + 2) * every;
}

void NetworkSession::sendProposal(const protocol::ProposalPayload& proposal) {
  // Every actor of the plan in force and of those coming (a joiner too).
  std::set<protocol::PeerId> to(membership_.plan.actors.begin(), membership_.plan.actors.end());
  for (const Upcoming& u : upcoming_) to.insert(u.plan.actors.begin(), u.plan.actors.end());
  to.erase(membership_.self);
  const double t = simulator_->state().t;
  for (const protocol::PeerId peer : to) exchange_->sendProposal(proposal, step_, t, peer);
}

std::optional<std::uint64_t> NetworkSession::agreedSwitchStep() const {
  if (upcoming_.empty() || !upcoming_.front().proposal) return std::nullopt;
  const Upcoming& next = upcoming_.front();
  const auto& actors = next.plan.actors;
  const auto staysIn = [&](protocol::PeerId a) { return std::find(actors.begin(), actors.end(), a) != actors.end(); };
  // A leaving peer's own proposal does not count (nobody waits for it); a staying one's does.
  std::optional<std::uint64_t> at;
  if (staysIn(membership_.self)) at = next.proposal;
  const auto proposed = exchange_->proposals(protocol::ProposalSubject::plan, next.plan.version);
  for (const protocol::PeerId a : membership_.plan.actors) {
    if (a == membership_.self || !staysIn(a)) continue;
    const auto p = proposed.find(a);
    if (p == proposed.end()) return std::nullopt;
    at = std::max(at.value_or(0), p->second);
  }
  return at ? at : next.proposal;  // nobody stays: this peer's own
}

void NetworkSession::switchPlan() {
  const protocol::PartitionPlan before = membership_.plan;
  membership_.plan = upcoming_.front().plan;
  upcoming_.pop_front();
  ++stats_.replans;
  replan();
  handOver(before, step_);  // the exact state of this very step
  updateDomain();
  awaitHandoffs();
  proposeUpcoming();
}

void NetworkSession::awaitHandoffs() {
  // The gained tiles' states before this peer sends them as ghosts or steps them.
  waitFor([&] { return awaiting_.empty(); }, [&] {
    return "lockstep: " + std::to_string(awaiting_.size()) + " tiles' hand-offs for plan " + std::to_string(membership_.plan.version) +
           " at step " + std::to_string(step_) + " did not arrive within " + std::to_string(options_.lockstepPatience.count()) + " ms";
  });
}

void NetworkSession::awaitJoin() {
  if (!joining_) return;
  waitFor([&] { return awaiting_.empty(); }, [&] {
    return "lockstep: joining a running session, the hand-offs of " + std::to_string(awaiting_.size()) + " of " +
           std::to_string(region_.tiles.size()) + " tiles did not arrive within " + std::to_string(options_.lockstepPatience.count()) + " ms";
  });
  std::optional<std::pair<std::uint64_t, double>> at;
  for (const auto& tile : region_.tiles) {
    const auto x = exchange_->latestHandoff(tile, Field::x);
    if (!x) throw std::logic_error("lockstep: joining, tile " + std::to_string(tile.code()) + " is no longer awaited but has no hand-off");
    const std::pair<std::uint64_t, double> here{x->step, x->time};
    if (at && *at != here) {
      throw std::runtime_error("lockstep: joining a running session, hand-offs of steps " + std::to_string(at->first) + " and " +
                               std::to_string(here.first) + " came for one plan");
    }
    at = here;
  }
  physics::State state = simulator_->state();
  state.t = at->second;
  simulator_->setState(std::move(state));
  step_ = at->first;
  nextReplication_ = at->second;
  joining_ = false;
  dt_ = simulator_->nextStep();
}

bool NetworkSession::waitFor(const std::function<bool()>& done, const std::function<std::string()>& what) {
  const auto start = std::chrono::steady_clock::now();
  receive();
  bool waited = false;
  while (!done()) {
    waited = true;
    const auto now = std::chrono::steady_clock::now();
    if (now - start > options_.lockstepPatience) throw LockstepStalled(what());
    if (faults_) faults_->pump(now);
    exchange_->retransmit(options_.retransmitAfter);
    socket_.wait(std::chrono::milliseconds(1));
    if (onWait_) onWait_();
    receive();
  }
  return waited;
}

void NetworkSession::handOver(const protocol::PartitionPlan& before, std::uint64_t step) {
  const protocol::PartitionPlan& after = membership_.plan;
  if (before.owners.size() != after.owners.size()) return;
  const auto all = tree_.tilesAtDepth(after.tileDepth);
  const protocol::PeerId self = membership_.self;
  std::map<protocol::PeerId, std::vector<protocol::TileId>> lost;
  const auto now = std::chrono::steady_clock::now();
  for (std::size_t i = 0; i < all.size(); ++i) {
    const protocol::PeerId was = before.owners[i], is = after.owners[i];
    if (was == self && is != self) lost[is].push_back(all[i]);
    if (is != self || was == self) continue;
    // Gained from an actor that stays in the session: wait for its hand-off. From one the plan
    // no longer names (it left, died or hung; its hand-off never comes, whether or not the
    // peer list has caught up yet): resume from the replica at once.
    const bool stays = std::find(after.actors.begin(), after.actors.end(), was) != after.actors.end();
    if (stays && membership_.peers.count(was)) {
      awaiting_[all[i].code()] = now;
    } else {
      takeOver(all[i]);
    }
  }
  for (auto it = awaiting_.begin(); it != awaiting_.end();) {  // tiles lost again before they came
    const std::size_t index = it->first - firstCode_;
    it = index < ownsTile_.size() && ownsTile_[index] ? std::next(it) : awaiting_.erase(it);
  }
  const physics::State& s = simulator_->state();
  for (const auto& [to, tiles] : lost) {
    // A peer joining the session first hears of the pokes acting now, as this peer applies them
    // (lockstep: before its tiles, which it waits for and then steps).
    if (std::find(before.actors.begin(), before.actors.end(), to) == before.actors.end()) {
      bool told = false;
      for (const auto& [id, poke] : started_) {
        if (poke.onsetSeconds + poke.durationSeconds <= s.t) continue;
        exchange_->sendProposal({protocol::ProposalSubject::pokeInForce, id, step, poke}, step, s.t, to);
        told = true;
      }
      if (told && scene_.network.coupling == protocol::Coupling::Lockstep) {
        waitFor([&] { return exchange_->unacknowledgedProposals(to) == 0; }, [&] {
          return "lockstep: peer " + std::to_string(to) + " did not acknowledge the pokes in force within " +
                 std::to_string(options_.lockstepPatience.count()) + " ms";
        });
      }
    }
    exchange_->sendHandoff(tiles, s.x, s.v, step, s.t, after.version, to);
    stats_.handoffsOut += tiles.size();
  }
}

void NetworkSession::settleHandoffs() {
  if (awaiting_.empty()) return;
  const auto now = std::chrono::steady_clock::now();
  bool changed = false;
  for (auto it = awaiting_.begin(); it != awaiting_.end();) {
    const protocol::TileId tile = *protocol::TileId::fromCode(it->first);
    const auto x = exchange_->latestHandoff(tile, Field::x), v = exchange_->latestHandoff(tile, Field::v);
    const bool arrived = x && v && x->handoff == membership_.plan.version && v->handoff == membership_.plan.version;
    if (arrived || (!joining_ && now - it->second > options_.handoffPatience)) {  // a joiner needs their step
      (arrived ? stats_.handoffsIn : stats_.handoffTimeouts) += 1;
      if (!arrived) takeOver(tile);
      it = awaiting_.erase(it);
      changed = true;
    } else {
      ++it;
    }
  }
  if (changed) updateDomain();
}

void NetworkSession::takeOver(const protocol::TileId& tile) {
  const double now = simulator_->state().t;
  const auto held = exchange_->latest(tile, Field::x);
  ++stats_.takeovers;
  stats_.takeoverAgeSeconds = std::max(stats_.takeoverAgeSeconds, held ? std::max(0.0, now - held->time) : now);
  // The replica holds x; v, which replication does not carry, from its last two states (with
  // v left as it was, the tile would restart at rest and lose its momentum: at 200 Hz that put
  // 0.59 of the largest displacement into the error against one peer).
  if (const auto rate = exchange_->rateOfChange(tile, Field::x)) {
    const auto& nodes = exchange_->nodesOf(tile);
    for (std::size_t i = 0; i < nodes.size(); ++i) inboxV_[nodes[i]] = (*rate)[i];
    simulator_->updateReplica({}, nodes, inboxX_, inboxV_);
  }
}

bool NetworkSession::integrates(const protocol::TileId& tile) const {
  if (!simulator_) return false;
  const std::size_t index = tile.code() - firstCode_;
  if (index >= ownsTile_.size() || !ownsTile_[index] || awaiting_.count(tile.code())) return false;
  for (std::size_t i = 0; i < rest_.size(); ++i) {
    if (region_.tiles[i] == tile) return !rest_[i].asleep;
  }
  return true;
}

void NetworkSession::updateDomain() {
  if (!simulator_) return;
  if (scene_.network.coupling == protocol::Coupling::Lockstep) {
    simulator_->setDomain(region_.domain);
    return;
  }
  std::vector<protocol::DistinctId> nodes;
  for (std::size_t i = 0; i < region_.tiles.size(); ++i) {
    if (awaiting_.count(region_.tiles[i].code())) continue;
    if (!rest_.empty() && rest_[i].asleep) continue;
    const auto& owned = exchange_->nodesOf(region_.tiles[i]);
    nodes.insert(nodes.end(), owned.begin(), owned.end());
  }
  simulator_->setDomain(physics::NodeDomain::of(nodes));
}

void NetworkSession::addPoke(const protocol::Poke& poke) {
  if (!simulator_) return;
  if (scene_.network.coupling == protocol::Coupling::Lockstep) {
    proposePoke(poke);
    return;
  }
  const std::uint64_t id = protocol::pokeId(poke);
  if (!knownPokes_.insert(id).second) return;  // told of it already (by the coordinator, or as a poke in force)
  protocol::Poke now = poke;  // loose: an onset already past acts from now
  now.onsetSeconds = std::max(now.onsetSeconds, time());
  simulator_->addPoke(now);
  started_.emplace_back(id, now);
}

void NetworkSession::adoptPokesInForce() {
  for (const auto& [id, poke] : exchange_->takePokesInForce()) {
    if (std::any_of(started_.begin(), started_.end(), [&](const auto& s) { return s.first == id; })) continue;
    // As its sender applies it: a proposal of the same poke still pending here is void.
    pendingPokes_.erase(std::remove_if(pendingPokes_.begin(), pendingPokes_.end(), [&](const PendingPoke& p) { return p.id == id; }),
                        pendingPokes_.end());
    knownPokes_.insert(id);
    simulator_->addPoke(poke);
    started_.emplace_back(id, poke);
  }
}

void NetworkSession::proposePoke(const protocol::Poke& poke) {
  const std::uint64_t id = protocol::pokeId(poke);
  if (!knownPokes_.insert(id).second) return;  // heard of already (from the coordinator, or another actor's proposal)
  const std::uint64_t at = proposalStep();
  pendingPokes_.push_back({poke, id, at});
  sendProposal({protocol::ProposalSubject::poke, id, at, poke});
}

bool NetworkSession::leaving(protocol::PeerId actor) const {
  if (actor != membership_.self && !knows(actor)) return true;
  return std::any_of(upcoming_.begin(), upcoming_.end(), [&](const Upcoming& u) {
    return std::find(u.plan.actors.begin(), u.plan.actors.end(), actor) == u.plan.actors.end();
  });
}

std::optional<std::uint64_t> NetworkSession::agreedPokeStep(const PendingPoke& pending) const {
  std::uint64_t at = pending.proposal;
  const auto proposed = exchange_->proposals(protocol::ProposalSubject::poke, pending.id);
  for (const protocol::PeerId a : membership_.plan.actors) {
    if (a == membership_.self || leaving(a)) continue;  // one leaving (or gone) is not waited for
    const auto p = proposed.find(a);
    if (p == proposed.end()) return std::nullopt;
    at = std::max(at, p->second);
  }
  return at;
}

void NetworkSession::startAgreedPokes() {
  for (std::size_t i = 0; i < pendingPokes_.size();) {
    const PendingPoke& pending = pendingPokes_[i];
    if (!agreedPokeStep(pending) && step_ >= pending.proposal) {
      waitFor([&] { return agreedPokeStep(pendingPokes_[i]).has_value(); }, [&] {
        return "lockstep: not every actor proposed a step for a poke on face " + std::to_string(pendingPokes_[i].poke.face) +
               " within " + std::to_string(options_.lockstepPatience.count()) + " ms (at step " + std::to_string(step_) + ")";
      });
    }
    const auto at = agreedPokeStep(pendingPokes_[i]);
    if (at && *at <= step_) {
      protocol::Poke poke = pendingPokes_[i].poke;  // an onset already past acts from this step, on every actor alike
      poke.onsetSeconds = std::max(poke.onsetSeconds, simulator_->state().t);
      simulator_->addPoke(poke);
      started_.emplace_back(pendingPokes_[i].id, poke);
      pendingPokes_.erase(pendingPokes_.begin() + std::ptrdiff_t(i));
    } else {
      ++i;
    }
  }
}

void NetworkSession::replan() {
  const protocol::PartitionPlan& plan = membership_.plan;
  const auto all = tree_.tilesAtDepth(plan.tileDepth);
  firstCode_ = all.front().code();
  region_ = simulator_ ? regionOf(tree_, plan, membership_.self, rings_) : Region{};
  if (simulator_) simulator_->setDomain(region_.domain);
  ownsTile_.assign(all.size(), 0);
  for (const auto& tile : region_.tiles) ownsTile_[tile.code() - firstCode_] = 1;
  needGhost_.assign(all.size(), 0);
  ghostTiles_.clear();
  sendGhosts_.clear();
  if (scene_.network.coupling == protocol::Coupling::Lockstep && simulator_) {
    for (const auto& tile : tilesTouching(tree_, plan.tileDepth, region_.ghosts)) {
      needGhost_[tile.code() - firstCode_] = 1;
      ghostTiles_.push_back(tile);
    }
    // The owned tiles each other actor's ghost rings touch.
    for (const protocol::PeerId other : plan.actors) {
      if (other == membership_.self) continue;
      const Region theirs = regionOf(tree_, plan, other, rings_);
      for (const auto& tile : tilesTouching(tree_, plan.tileDepth, theirs.ghosts)) {
        if (ownsTile_[tile.code() - firstCode_]) sendGhosts_[other].push_back(tile);
      }
    }
  }
  // Sleeping starts with every owned tile awake.
  rest_.clear();
  if (sleeping() && simulator_) {  // a viewer integrates nothing and sleeps nothing
    const physics::State& state = simulator_->state();
    for (const auto& tile : region_.tiles) {
      TileRest r;
      r.nodes = tree_.ownedNodes(tile);
      const physics::NodeDomain inside = physics::NodeDomain::of(r.nodes);
      r.around = ghostRings(tree_.grid(), inside, 1).front();
      for (const auto id : r.nodes) r.lastX.push_back(state.x[id]);
      rest_.push_back(std::move(r));
    }
  }
  replicationLists();
}

void NetworkSession::replicationLists() {
  // Replication: every owned tile to every peer, but those a lockstep actor gets raw.
  replicateTo_.clear();
  for (const auto& [peer, endpoint] : membership_.peers) {
    const auto raw = sendGhosts_.find(peer);
    auto& tiles = replicateTo_[peer];
    for (const auto& tile : region_.tiles) {
      if (raw == sendGhosts_.end() || std::find(raw->second.begin(), raw->second.end(), tile) == raw->second.end()) tiles.push_back(tile);
    }
  }
}

double NetworkSession::time() const { return simulator_ ? simulator_->state().t : viewerReplica_.t; }

const physics::State& NetworkSession::replica() const { return simulator_ ? simulator_->state() : viewerReplica_; }

TileExchange::Verdict NetworkSession::verdict(const net::TileArrival& state, protocol::Encoding encoding) const {
  const std::size_t index = state.tile.code() - firstCode_;
  if (index >= ownsTile_.size()) return TileExchange::Verdict::Skip;
  if (state.handoff) {  // the exact state of a tile handed to this peer
    if (ownsTile_[index] && awaiting_.count(state.tile.code())) return TileExchange::Verdict::Apply;
    // Sent under a plan this peer has not heard of yet: it waits aside in the exchange until the plan is here.
    return *state.handoff > membership_.plan.version ? TileExchange::Verdict::Defer : TileExchange::Verdict::Skip;
  }
  if (ownsTile_[index]) return TileExchange::Verdict::Skip;  // this peer's own tile: it holds the truth
  if (!needGhost_[index]) return TileExchange::Verdict::Apply;
  // Lockstep ghosts: the exact state of this very step only.
  if (encoding != protocol::Encoding::raw) return TileExchange::Verdict::Ignore;
  if (state.step > step_) return TileExchange::Verdict::Defer;
  if (state.step < step_) return TileExchange::Verdict::Skip;
  return TileExchange::Verdict::Apply;
}

void NetworkSession::receive() {
  const auto filter = [this](const net::TileArrival& s, protocol::Encoding e) { return verdict(s, e); };
  std::vector<net::TileArrival> arrivals;
  if (simulator_) {
    // Into the inbox, then only the nodes that came into the simulator: at the cost of what
    // arrived, not of the surface.
    arrivals = exchange_->receive(inboxX_, inboxV_, filter);
    if (!arrivals.empty()) {
      takeX_.clear();
      takeV_.clear();
      for (const auto& a : arrivals) {
        const auto& nodes = exchange_->nodesOf(a.tile);
        auto& take = a.field == Field::x ? takeX_ : takeV_;
        take.insert(take.end(), nodes.begin(), nodes.end());
      }
      simulator_->updateReplica(takeX_, takeV_, inboxX_, inboxV_);
    }
  } else {
    arrivals = exchange_->receive(viewerReplica_.x, viewerReplica_.v, filter);
    for (const auto& a : arrivals) viewerReplica_.t = std::max(viewerReplica_.t, a.time);
  }
  for (const auto& a : arrivals) {
    latestPeerTime_ = std::max(latestPeerTime_.value_or(a.time), a.time);
    latestPeerStep_ = std::max(latestPeerStep_.value_or(a.step), a.step);
  }
  if (simulator_) settleHandoffs();
  if (simulator_) adoptPokesInForce();
  if (simulator_ && scene_.network.coupling == protocol::Coupling::Lockstep) {
    for (const auto& poke : exchange_->takeProposedPokes()) proposePoke(poke);  // heard of from another actor first
  }
}

void NetworkSession::startAt(double t) {
  if (!std::isfinite(t) || t < 0) throw std::invalid_argument("NetworkSession::startAt: " + std::to_string(t) + " s");
  if (!simulator_) {
    viewerReplica_.t = t;
    return;
  }
  if (scene_.network.coupling == protocol::Coupling::Lockstep && step_ > 0) {
    throw std::logic_error("NetworkSession::startAt: a lockstep peer's clock is its step count, fixed once it stepped");
  }
  physics::State state = simulator_->state();
  state.t = t;
  simulator_->setState(std::move(state));
  nextReplication_ = t;
}

std::size_t NetworkSession::tilesAwake() const {
  if (rest_.empty()) return region_.tiles.size();
  return std::size_t(std::count_if(rest_.begin(), rest_.end(), [](const TileRest& r) { return !r.asleep; }));
}

void NetworkSession::judgeSleep() {
  const double threshold = scene_.network.sleepThreshold, period = 1.0 / scene_.network.replicationHz;
  const physics::State& s = simulator_->state();
  // Forces now or at the next tick (a poke about to start wakes its tiles in time).
  forces_.resize(simulator_->size());
  nextForces_.resize(simulator_->size());
  const bool forcedNow = simulator_->forcesAt(s.t, forces_);
  const bool forcedNext = simulator_->forcesAt(s.t + period, nextForces_);
  const bool forced = forcedNow || forcedNext;
  if (!forcedNow) std::fill(forces_.begin(), forces_.end(), 0.0);
  if (forcedNext) {
    for (std::size_t i = 0; i < forces_.size(); ++i) forces_[i] = std::abs(forces_[i]) + std::abs(nextForces_[i]);
  }
  bool changed = false;
  for (TileRest& r : rest_) {
    if (r.asleep) {
      bool wake = false;
      for (std::size_t k = 0; k < r.around.size() && !wake; ++k) wake = std::abs(s.x[r.around[k]] - r.aroundX[k]) > threshold;
      if (forced) {
        for (const auto id : r.nodes) wake = wake || forces_[id] != 0;
      }
      if (wake) {
        r.asleep = false;
        changed = true;
        ++stats_.tilesWoke;
      }
    } else {
      double moved = 0, speed = 0;
      for (std::size_t k = 0; k < r.nodes.size(); ++k) {
        moved = std::max(moved, std::abs(s.x[r.nodes[k]] - r.lastX[k]));
        speed = std::max(speed, std::abs(s.v[r.nodes[k]]));
      }
      bool pushed = false;
      if (forced) {
        for (const auto id : r.nodes) pushed = pushed || forces_[id] != 0;
      }
      if (moved < threshold && speed * period < threshold && !pushed) {
        r.asleep = true;
        changed = true;
        ++stats_.tilesFellAsleep;
        r.aroundX.clear();
        for (const auto id : r.around) r.aroundX.push_back(s.x[id]);
      }
    }
    for (std::size_t k = 0; k < r.nodes.size(); ++k) r.lastX[k] = s.x[r.nodes[k]];
  }
  ++stats_.sleepChecks;
  stats_.awakeFractionSum += rest_.empty() ? 1.0 : double(tilesAwake()) / double(rest_.size());
  if (changed) updateDomain();
}

void NetworkSession::replicate(bool force) {
  if (!simulator_ || region_.tiles.empty()) return;
  const double now = simulator_->state().t;
  if (!force && now < nextReplication_) return;
  const double period = 1.0 / scene_.network.replicationHz;
  nextReplication_ = std::max(nextReplication_ + period, now);
  ++stats_.replications;
  // Which tiles were asleep before this tick: they have sent their rest state already.
  std::vector<char> wasAsleep(rest_.size(), 0);
  for (std::size_t i = 0; i < rest_.size(); ++i) wasAsleep[i] = rest_[i].asleep;
  if (sleeping()) judgeSleep();
  const physics::State& s = simulator_->state();
  const std::uint64_t step = scene_.network.coupling == protocol::Coupling::Lockstep ? step_ : stats_.replications;
  for (const auto& [peer, all] : replicateTo_) {
    std::vector<protocol::TileId> tiles;  // not those still waiting for their hand-off: not ours to tell yet
    for (const auto& tile : all) {
      if (!awaiting_.count(tile.code())) tiles.push_back(tile);
    }
    if (rest_.empty() || force) {
      exchange_->send(tiles, s.x, {}, step, s.t, TileExchange::Mode::Replicate, peer);
      continue;
    }
    // Sleeping: awake tiles, and those that fell asleep at this tick (their last state), and the
    // resting ones that complete a coarse tile with them.
    std::vector<protocol::TileId> moving;
    for (std::size_t i = 0; i < rest_.size(); ++i) {
      if (!wasAsleep[i] && !awaiting_.count(region_.tiles[i].code())) moving.push_back(region_.tiles[i]);
    }
    exchange_->send(withRestingSiblings(moving, tiles), s.x, {}, step, s.t, TileExchange::Mode::Replicate, peer);
  }
}

std::vector<protocol::TileId> NetworkSession::withRestingSiblings(const std::vector<protocol::TileId>& moving,
                                                                const std::vector<protocol::TileId>& sendable) const {
  const int planDepth = membership_.plan.tileDepth;
  const int top = exchange_->mergeDepth();
  if (moving.empty() || top >= planDepth || scene_.network.encoding != protocol::TileEncoding::Quantised) return moving;
  std::set<std::uint32_t> mine, chosen;
  for (const auto& tile : sendable) mine.insert(tile.code());
  for (const auto& tile : moving) chosen.insert(tile.code());
  std::vector<protocol::TileId> out = moving;
  std::set<std::uint32_t> visited;
  // Top down: the coarsest tile under which every plan tile is this peer's to send and one moves.
  const std::function<void(const protocol::TileId&)> complete = [&](const protocol::TileId& tile) {
    if (tile.depth == planDepth) return;
    const auto parts = tree_.descendants(tile, planDepth);
    const bool whole = std::all_of(parts.begin(), parts.end(), [&](const auto& p) { return mine.count(p.code()); });
    const bool stirs = std::any_of(parts.begin(), parts.end(), [&](const auto& p) { return chosen.count(p.code()); });
    if (!stirs) return;
    if (whole) {
      for (const auto& p : parts) {
        if (chosen.insert(p.code()).second) out.push_back(p);
      }
      return;
    }
    for (const auto& child : tree_.children(tile)) complete(child);
  };
  for (const auto& tile : moving) {
    protocol::TileId t = tile;
    while (t.depth > top) t = *tree_.parent(t);
    if (visited.insert(t.code()).second) complete(t);
  }
  return out;
}

void NetworkSession::flush() {
  replicate(true);
  exchange_->retransmit(options_.retransmitAfter);
}

void NetworkSession::lockstepStep() {
  const std::uint64_t every = std::uint64_t(options_.lockstepStepsPerExchange);
  if (!awaiting_.empty()) awaitHandoffs();  // a switch whose hand-offs were late (LockstepStalled)
  if (!upcoming_.empty() && step_ % every == 0) {
    // Re-planning: this peer stays at its own proposal until it knows every staying actor's.
    if (!agreedSwitchStep() && step_ >= upcoming_.front().proposal.value_or(0)) {
      waitFor([&] { return agreedSwitchStep().has_value(); }, [&] {
        return "lockstep: not every staying actor proposed a step for plan " + std::to_string(upcoming_.front().plan.version) +
               " within " + std::to_string(options_.lockstepPatience.count()) + " ms (at step " + std::to_string(step_) + ")";
      });
    }
    const auto at = agreedSwitchStep();
    if (at && *at <= step_) switchPlan();  // below it only for a leaving peer that heard late
  }
  if (!pendingPokes_.empty() && step_ % every == 0) startAgreedPokes();
  const physics::State& s = simulator_->state();
  const auto seconds = [](auto from, auto to) { return std::chrono::duration<double>(to - from).count(); };
  const auto sending = std::chrono::steady_clock::now();
  if (step_ % every != 0) {  // between exchanges: the ghosts of the last one serve
    receive();
    const auto stepping = std::chrono::steady_clock::now();
    stats_.lockstepReceiveSeconds += seconds(sending, stepping);
    advanceOneStep(stepping);
    return;
  }
  for (const auto& [peer, tiles] : sendGhosts_) exchange_->send(tiles, s.x, s.v, step_, s.t, TileExchange::Mode::Reliable, peer);
  const auto start = std::chrono::steady_clock::now();
  stats_.lockstepSendSeconds += seconds(sending, start);
  // The ghosts of an actor a coming plan drops (it left or died) are not waited for past the
  // hand-off patience, nor at all once it is gone from the peer list: its tiles resume from the
  // replica at the switch.
  const auto missing = [&](const protocol::TileId& tile, Field field) {
    const auto held = exchange_->latest(tile, field);
    // The exact state of this step: a quantised replica of it (its sender replicated at this
    // very step) would make the step differ from one peer's.
    if (held && held->step == step_ && held->exact) return false;
    const protocol::PeerId owner = membership_.plan.owners[tile.code() - firstCode_];
    if (upcoming_.empty() || !leaving(owner)) return true;
    return knows(owner) && std::chrono::steady_clock::now() - start <= options_.handoffPatience;  // gone from the list: at once
  };
  const auto ready = [&] {
    for (const auto& tile : ghostTiles_) {
      if (missing(tile, Field::x) || missing(tile, Field::v)) return false;
    }
    return true;
  };
  const bool waited = waitFor(ready, [&] {
    std::string what;
    for (const auto& tile : ghostTiles_) {
      for (const Field field : {Field::x, Field::v}) {
        if (!missing(tile, field)) continue;
        const auto held = exchange_->latest(tile, field);
        what = "tile " + std::to_string(tile.code()) + (field == Field::x ? " x" : " v") +
               (held ? " (held: step " + std::to_string(held->step) + " from peer " + std::to_string(held->sender) + ")" : " (never received)");
        break;
      }
      if (!what.empty()) break;
    }
    return "lockstep: the ghosts of step " + std::to_string(step_) + " did not all arrive within " +
           std::to_string(options_.lockstepPatience.count()) + " ms; missing " + what + "; " +
           std::to_string(exchange_->counters().heldAside) + " held aside, " + std::to_string(exchange_->counters().deferred) +
           " deferred, " + std::to_string(exchange_->counters().replays) + " replays, " +
           std::to_string(exchange_->counters().stale) + " stale";
  });
  const auto received = std::chrono::steady_clock::now();
  stats_.lockstepReceiveSeconds += seconds(start, received);
  if (waited) {
    ++stats_.lockstepWaits;
    stats_.lockstepWaitSeconds += seconds(start, received);
  }
  advanceOneStep(received);
}

void NetworkSession::advanceOneStep(std::chrono::steady_clock::time_point from) {
  const physics::RunReport report = simulator_->advanceTo(lockstepTarget(*simulator_, dt_));
  stats_.lockstepStepSeconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - from).count();
  if (report.outcome != physics::RunOutcome::Completed) throw std::runtime_error("lockstep: " + report.message);
  ++step_;
  stats_.steps = simulator_->stats().acceptedSteps;
  // Our own acks and retransmissions keep flowing while the others catch up.
  exchange_->retransmit(options_.retransmitAfter);
}

void NetworkSession::advanceTo(double t) {
  if (!simulator_) {
    receive();
    return;
  }
  if (scene_.network.coupling == protocol::Coupling::Lockstep) {
    awaitJoin();
    while (lockstepTarget(*simulator_, dt_) <= t * (1 + 1e-12)) {
      lockstepStep();
      replicate(false);
    }
    return;
  }
  receive();
  if (t > simulator_->state().t) {
    const physics::RunReport report = simulator_->advanceTo(t);
    if (report.outcome != physics::RunOutcome::Completed) throw std::runtime_error(report.message);
  }
  stats_.steps = simulator_->stats().acceptedSteps;
  replicate(false);
  exchange_->retransmit(options_.retransmitAfter);
}

}  // namespace membrane::session
