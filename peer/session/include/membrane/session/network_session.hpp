#pragma once
// One peer of a multi-peer session (DESIGN.md, "Tiles, partitions, packets"): the simulator
// restricted to this peer's region under the partition plan, the tile exchange with the other
// peers over UDP, and the replica of the whole surface every peer holds.
//
// Per call to advanceTo(t):
// - loose (the paper's): receive what arrived (other peers' tiles into the replica; ghosts are
//   whatever came last), integrate the owned nodes to t with any integrator, and every
//   1 / replication_hz of simulated time send the owned tiles' x to every other peer (x only:
//   neither rendering nor loose ghosts read v).
// - lockstep (fixed-step explicit methods): one fixed step at a time; before each, send the
//   owned tiles the other actors' ghost rings touch (x and v, raw, Reliable: retransmitted until
//   acknowledged) and wait until every tile this peer's ghost rings touch has arrived at this
//   very step (a later step's state waits aside in the exchange, an earlier one is skipped). The owned nodes then
//   equal the one-peer run bit for bit. Replication to viewers follows replication_hz.
//   A new plan takes effect at a step the actors agree on: each actor that stays proposes the
//   exchange step two exchanges after its own (a re-plan datagram to every actor), waits there
//   until every staying actor's proposal is in, and all switch at the largest. At that step a
//   tile changing owner goes from its old owner to its new one as a hand-off of its exact x and
//   v, which the new owner waits for before it sends ghosts or steps: the run stays bit for bit
//   the one-peer run, and at no step is a tile integrated by two actors or by none. An actor
//   the new plan drops (it left or died) is not waited for once its ghosts are handoffPatience
//   late, or gone from the peer list: its tiles resume from the replica at the switch, as in
//   loose coupling. An actor joining
//   a running lockstep session waits for the hand-offs of its tiles and takes their step and
//   time as its own (awaitJoin).
// - a viewer integrates nothing: it only receives.
// A one-peer scene needs none of this: LocalSession, no socket.
//
// Single-threaded: the caller's loop owns it (the peer command paces it with the wall clock;
// tests and benches run it as fast as it goes).

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "membrane/geometry/grid_field.hpp"
#include "membrane/net/fault_injector.hpp"
#include "membrane/net/tile_exchange.hpp"
#include "membrane/net/udp_socket.hpp"
#include "membrane/physics/simulator.hpp"
#include "membrane/protocol/partition.hpp"
#include "membrane/protocol/scene.hpp"
#include "membrane/session/local_session.hpp"
#include "membrane/session/region.hpp"

namespace membrane::session {

/// Who this peer is in a session and who the others are (the coordinator's join kit).
struct Membership {
  std::uint64_t session = 0;  // protocol::sessionIdFromHex of the coordinator's id
  protocol::PeerId self = 0;
  protocol::PeerRole role = protocol::PeerRole::Actor;
  std::map<protocol::PeerId, net::UdpEndpoint> peers;  // the others and where they listen
  protocol::PartitionPlan plan;
};

/// Sleeping (scene.network.sleep_threshold > 0, loose coupling): a tile at rest is neither
/// integrated nor sent. At each replication tick an owned tile whose x moved less than the
/// threshold since the last tick, and whose |v| times the tick moves it less than that too,
/// falls asleep (its last state is sent once, so replicas hold it); it wakes when a node around
/// it (its ring outside the tile: an awake neighbour or a ghost) has moved more than the
/// threshold since it fell asleep, or a poke acts on one of its nodes.
struct NetworkStats {
  std::uint64_t steps = 0;              // accepted steps of this peer's simulator
  std::uint64_t lockstepWaits = 0;      // lockstep steps that had to wait for a ghost
  double lockstepWaitSeconds = 0;       // wall time spent waiting for ghosts
  // Where a lockstep step's wall time goes: sending this peer's ghost tiles, receiving the
  // others' (from the first receive until all are in, waits included), and the step itself.
  double lockstepSendSeconds = 0, lockstepReceiveSeconds = 0, lockstepStepSeconds = 0;
  std::uint64_t replications = 0;       // times the owned tiles were sent
  std::uint64_t replans = 0;
  std::uint64_t sleepChecks = 0;        // replication ticks that judged sleep
  double awakeFractionSum = 0;          // sum over them of the owned tiles awake / owned tiles
  std::uint64_t tilesFellAsleep = 0, tilesWoke = 0;
  std::uint64_t handoffsOut = 0;        // tiles handed to their new owner with their exact state
  std::uint64_t handoffsIn = 0;         // tiles taken over with the old owner's exact state
  std::uint64_t handoffTimeouts = 0;    // tiles taken over from the replica: no hand-off came in time
  // Tiles resumed from this peer's replica (their owner left or died, or its hand-off timed
  // out), and the simulated time that cost: the largest age of a replica state resumed (this
  // peer's time less the time of the tile's last state received; the whole time for a tile
  // never received).
  std::uint64_t takeovers = 0;
  double takeoverAgeSeconds = 0;
  double meanAwakeFraction() const { return sleepChecks ? awakeFractionSum / double(sleepChecks) : 1.0; }
};

/// Lockstep waited longer than its patience for another peer's ghost tiles.
class LockstepStalled : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Loose coupling's interface damping is for ghosts this many replication intervals old: the
/// mean age of a state held for one interval (0.5 and 1 both kept two real actors bounded for
/// 12 s where none grew to 1e6 m in 10 s; bench network's coupling lines measure what it costs
/// in error, integration.peers that the membrane stays bounded).
inline constexpr double kLooseInterfaceDelayIntervals = 0.5;

class NetworkSession {
 public:
  struct Options {
    std::optional<net::FaultConfig> faults;  // a fault injector in front of this peer's socket
    std::chrono::milliseconds retransmitAfter{20};
    std::chrono::milliseconds lockstepPatience{5000};  // longest wait for one step's ghosts
    std::chrono::milliseconds handoffPatience{500};    // longest wait for a gained tile's hand-off
    /// Lockstep: steps between ghost exchanges (protocol::kLockstepStepsPerExchange; the same for
    /// every peer of a session), >= 1.
    int lockstepStepsPerExchange = protocol::kLockstepStepsPerExchange;
    /// This peer joins a session whose actors already simulate: its first plan took its tiles
    /// from them, so each waits for its hand-off (loose coupling) before it is integrated.
    bool joiningRunningSession = false;
    /// Datagrams a second each sender address may have taken (net::ExchangeSettings); 0: no limit.
    double maxDatagramsPerSecond = net::kDefaultDatagramsPerSecond;
    Log log;
  };

  /// rest: the surface at the scene's physics level (sceneGeometry + atLevel). The plan must be
  /// of that level. invalid_argument for a plan of another level, a lockstep scene with an
  /// integrator that cannot run it, or a bad scene setting.
  NetworkSession(const protocol::Scene& scene, const geometry::GridField& rest, const protocol::SessionKey& key,
                 Membership membership, net::UdpSocket& socket, Options options);
  ~NetworkSession();

  void setPeers(const std::map<protocol::PeerId, net::UdpEndpoint>& peers);
  /// Whether this peer knows where `peer` listens.
  bool knows(protocol::PeerId peer) const { return membership_.peers.count(peer) > 0; }
  /// A new plan (a re-plan). Loose coupling hands tiles over with their exact state: a tile
  /// this peer loses is sent (x and v, raw, retransmitted until acknowledged) to its new owner
  /// and no longer integrated; a tile it gains from a peer still in the session is integrated
  /// only once that hand-off arrived (or after handoffPatience: from the replica, a dead
  /// owner's case). So no tile is ever integrated by two peers, and one in transit is held by
  /// its hand-off. Lockstep actors queue the plan and switch at the agreed step (the header
  /// comment); a lockstep viewer switches at once.
  void setPlan(const protocol::PartitionPlan& plan);
  /// Called about every millisecond while a lockstep actor waits (for ghosts, proposals,
  /// hand-offs): the caller's chance to hand it what its control channel brought meanwhile
  /// (setPlan, setPeers, addPoke), since an actor blocked at its proposal waits for the others to
  /// hear of the plan too. The hook must not advance this session.
  void setWaitHook(std::function<void()> hook) { onWait_ = std::move(hook); }
  /// Lockstep plans received and not yet in force.
  std::size_t upcomingPlans() const { return upcoming_.size(); }
  /// Lockstep: the step the next plan takes effect at, once every staying actor proposed.
  std::optional<std::uint64_t> agreedSwitchStep() const;
  /// Lockstep: steps taken (the session's step count: a joiner takes it from its hand-offs).
  std::uint64_t step() const { return step_; }
  /// A lockstep actor joining a running session (Options::joiningRunningSession): waits until
  /// the hand-offs of all its tiles arrived and takes their step and time. LockstepStalled after
  /// lockstepPatience. Nothing to do otherwise; advanceTo calls it first.
  void awaitJoin();
  /// Whether this peer integrates a tile now (owned, not asleep, not awaiting its hand-off).
  bool integrates(const protocol::TileId& tile) const;
  /// Tiles owned but waiting for their hand-off.
  std::size_t awaitingHandoffs() const { return awaiting_.size(); }
  /// A poke from the coordinator (REST, another actor) or this peer's own. Loose: it acts from
  /// its onset, or from now if that is past. Lockstep: the actors agree on the step it starts at
  /// as they agree on plans (each proposes one two exchanges ahead, carrying the poke, so an actor
  /// that did not hear of it learns of it; all start it at the largest), and an onset already
  /// past acts from that step's time: the same on every actor, so the run stays bit for bit the
  /// one-peer run with the poke starting there. A poke heard twice is taken once. A peer that
  /// hands tiles to one joining the session first tells it of the pokes acting now (as applied
  /// here; lockstep waits for its acknowledgement), which it takes as they are.
  void addPoke(const protocol::Poke& poke);
  /// Lockstep pokes heard of and not yet started.
  std::size_t pendingPokes() const { return pendingPokes_.size(); }

  /// Advances to simulated time t (see the header comment). LockstepStalled when a ghost does
  /// not come within the patience; the state is then that of the last completed step.
  void advanceTo(double t);
  /// Receives without stepping (a viewer's whole job; an actor between steps).
  void receive();
  /// Sends the owned tiles' x to every peer now, whatever the replication rate (before leaving,
  /// and at the end of scripted runs), and keeps retransmitting what is unacknowledged.
  void flush();

  double time() const;
  /// The latest simulated time another peer's packet carried (nullopt before any arrived): the
  /// session's clock, which a peer joining a running session starts from (startAt).
  std::optional<double> latestPeerTime() const { return latestPeerTime_; }
  /// The largest step another peer's packet carried (a viewer's frames say it).
  std::optional<std::uint64_t> latestPeerStep() const { return latestPeerStep_; }
  /// Sets this peer's simulated time (before it first advances): a loose peer joining a running
  /// session takes the others' clock, so scripted pokes and packet times agree. logic_error for
  /// lockstep once stepping began, whose step numbers must agree among the actors.
  void startAt(double t);
  /// The whole surface as this peer holds it: its own tiles exact, the others' as received.
  const physics::State& replica() const;
  const Region& region() const { return region_; }
  const protocol::PartitionPlan& plan() const { return membership_.plan; }
  const net::TileExchange& exchange() const { return *exchange_; }
  const physics::Simulator* simulator() const { return simulator_.get(); }
  const NetworkStats& stats() const { return stats_; }
  net::FaultInjector* faults() { return faults_.get(); }

 private:
  void replan();
  void replicationLists();
  void judgeSleep();
  void updateDomain();
  void takeOver(const protocol::TileId& tile);
  void handOver(const protocol::PartitionPlan& before, std::uint64_t step);  // step: the hand-offs' label (lockstep: the switch step)
  void settleHandoffs();
  bool sleeping() const { return scene_.network.sleepThreshold > 0 && scene_.network.coupling == protocol::Coupling::Loose; }
  void replicate(bool force);
  // Sleeping tiles are not sent alone; but where the others of a coarse tile move (the exchange
  // then sends them in one datagram), a resting one rides along at almost no cost (its deltas
  // are 0): its moving siblings alone would go a datagram each. `sendable`: what may be sent.
  std::vector<protocol::TileId> withRestingSiblings(const std::vector<protocol::TileId>& moving,
                                                    const std::vector<protocol::TileId>& sendable) const;
  void lockstepStep();
  // Lockstep re-planning: proposes the first upcoming plan's switch step to the other actors (once).
  void proposeUpcoming();
  // The first upcoming plan takes effect now (step_ is its agreed step): hand-offs out, and in.
  void switchPlan();
  void awaitHandoffs();  // lockstep: until every gained tile's hand-off is in
  struct PendingPoke {   // lockstep: a poke waiting for its agreed step
    protocol::Poke poke;
    std::uint64_t id = 0;        // protocol::pokeId
    std::uint64_t proposal = 0;  // this peer's proposed step
  };
  void proposePoke(const protocol::Poke& poke);
  std::uint64_t proposalStep() const;                            // the step this peer proposes now
  void sendProposal(const protocol::ProposalPayload& proposal);  // to the actors of the plans in force and coming
  std::optional<std::uint64_t> agreedPokeStep(const PendingPoke& pending) const;
  void startAgreedPokes();  // at an exchange step: the pokes agreed to start here (waiting at this peer's proposal)
  // An actor a coming plan drops, or gone from the peer list: not waited for.
  bool leaving(protocol::PeerId actor) const;
  void adoptPokesInForce();  // what a peer handing this one tiles said acts now
  // Receives until done() (retransmitting, pumping faults); LockstepStalled with what() after
  // lockstepPatience. Whether it had to wait.
  bool waitFor(const std::function<bool()>& done, const std::function<std::string()>& what);
  void advanceOneStep(std::chrono::steady_clock::time_point from);  // lockstep: the step itself, timed from `from`
  net::TileExchange::Verdict verdict(const net::TileArrival& state, protocol::Encoding encoding) const;

  protocol::Scene scene_;
  protocol::TileTree tree_;
  Membership membership_;
  Options options_;
  net::UdpSocket& socket_;
  std::unique_ptr<net::FaultInjector> faults_;
  std::unique_ptr<net::TileExchange> exchange_;
  std::unique_ptr<physics::Simulator> simulator_;  // null for a viewer
  physics::State viewerReplica_;                   // a viewer's replica (an actor's is its simulator's state)
  std::vector<double> inboxX_, inboxV_;            // an actor's staging for replica writes: what the exchange wrote, a takeover's v
  std::vector<protocol::DistinctId> takeX_, takeV_;
  Region region_;
  int rings_ = 1;
  double dt_ = 0;                                  // lockstep's fixed step
  std::uint64_t step_ = 0;                         // lockstep: steps taken
  double nextReplication_ = 0;
  std::optional<double> latestPeerTime_;
  std::optional<std::uint64_t> latestPeerStep_;
  std::uint64_t handoffStep_ = 0;                  // labels of hand-offs sent
  // lockstep: for each other actor, the owned tiles its ghost rings touch (sent raw every step,
  // and so left out of its replication)
  std::map<protocol::PeerId, std::vector<protocol::TileId>> sendGhosts_;
  std::map<protocol::PeerId, std::vector<protocol::TileId>> replicateTo_;  // the rest, per peer
  std::vector<char> needGhost_;                    // lockstep: by tile index, whether this peer's ghosts touch it
  std::vector<protocol::TileId> ghostTiles_;       // the same as a list
  std::vector<char> ownsTile_;                     // by tile index
  std::uint32_t firstCode_ = 0;                    // the code of the plan depth's first tile
  NetworkStats stats_;
  struct TileRest {                                // sleeping: per owned tile, in region_.tiles order
    std::vector<protocol::DistinctId> nodes, around;  // its owned nodes; its ring outside it
    std::vector<double> lastX;                      // its x at the last tick
    std::vector<double> aroundX;                    // the ring's x when it fell asleep
    bool asleep = false;
  };
  std::vector<TileRest> rest_;
  std::vector<double> forces_, nextForces_;
  std::map<std::uint32_t, std::chrono::steady_clock::time_point> awaiting_;  // tile code -> since when
  struct Upcoming {                                // lockstep: a plan not yet in force
    protocol::PartitionPlan plan;
    std::optional<std::uint64_t> proposal;         // this peer's proposed switch step, once sent
  };
  std::deque<Upcoming> upcoming_;
  std::function<void()> onWait_;
  std::vector<PendingPoke> pendingPokes_;
  std::set<std::uint64_t> knownPokes_;             // ids of the pokes proposed (lockstep) or started
  std::vector<std::pair<std::uint64_t, protocol::Poke>> started_;  // pokes added (not the scene's): id as first heard, as applied
  bool joining_ = false;                           // lockstep: waiting for the hand-offs that give this joiner its step

 public:
  /// The owned tiles awake now (all of them without sleeping).
  std::size_t tilesAwake() const;
};

/// Lockstep's next target time from `now`: one fixed step dt, or less where a poke starts or
/// stops first (the simulator ends steps there, and a step split in two would use ghosts one
/// sub-step old). The one-peer reference of a lockstep run advances by the same targets.
double lockstepTarget(const physics::Simulator& simulator, double dt);

/// The bounding-box diagonal of a surface (the scale quantised replication is relative to).
double boundingDiagonal(const geometry::GridField& surface);

}  // namespace membrane::session
