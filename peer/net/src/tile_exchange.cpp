#include "membrane/net/tile_exchange.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

namespace membrane::net {
namespace {

using protocol::Field;
using protocol::PeerId;

// States kept per tile and field as delta bases, on either side: the newest few, so an ack
// that arrives a few sends late still names a state both sides hold.
constexpr std::size_t kHistory = 8;

template <class History>
const std::vector<double>* find(const History& history, std::uint64_t step) {
  for (const auto& [s, values] : history) {
    if (s == step) return &values;
  }
  return nullptr;
}

template <class History>
void remember(History& history, std::uint64_t step, std::vector<double> values) {
  for (auto& [s, held] : history) {
    if (s == step) {  // the same step again (a flush): the newest content stands for it
      held = std::move(values);
      return;
    }
  }
  history.emplace_back(step, std::move(values));
  while (history.size() > kHistory) history.pop_front();
}

}  // namespace

int mergeDepthOf(const protocol::TileTree& tree, int tileDepth) {
  int depth = tileDepth;
  while (depth > 0 && tree.maxOwnedNodes(depth - 1) <= kMaxMergedValues) --depth;
  return depth;
}

std::uint64_t ExchangeCounters::droppedTotal() const { return std::accumulate(dropped.begin(), dropped.end(), std::uint64_t(0)); }

TileExchange::TileExchange(UdpSocket& socket, const protocol::TileTree& tree, int tileDepth, const protocol::SessionKey& key,
                           ExchangeSettings settings, FaultInjector* faults)
    : socket_(socket), tree_(tree), tileDepth_(tileDepth), key_(key), settings_(std::move(settings)), faults_(faults),
      rate_(settings_.maxDatagramsPerSecond) {
  if (tileDepth < 0 || tileDepth > tree.grid().level()) {
    throw std::invalid_argument("TileExchange: tile depth " + std::to_string(tileDepth) + " is not 0.." +
                                std::to_string(tree.grid().level()));
  }
  if (!(settings_.scale > 0) || !std::isfinite(settings_.scale)) {
    throw std::invalid_argument("TileExchange: the quantisation scale must be positive and finite");
  }
  if (settings_.bits < protocol::kMinQuantisationBits || settings_.bits > protocol::kMaxQuantisationBits) {
    throw std::invalid_argument("TileExchange: bits must be 1..32, got " + std::to_string(settings_.bits));
  }
  for (const auto& tile : tree_.tilesAtDepth(tileDepth)) owned_[tile.code()] = tree_.ownedNodes(tile);
  mergeDepth_ = mergeDepthOf(tree_, tileDepth);
  for (int depth = mergeDepth_; depth < tileDepth; ++depth) {
    for (const auto& tile : tree_.tilesAtDepth(depth)) {
      Coarse& c = coarse_[tile.code()];
      c.parts = tree_.descendants(tile, tileDepth);
      c.offsets.push_back(0);
      for (const auto& part : c.parts) {
        const auto& nodes = owned_.at(part.code());
        c.nodes.insert(c.nodes.end(), nodes.begin(), nodes.end());
        c.offsets.push_back(c.nodes.size());
      }
    }
  }
}

void TileExchange::setPeers(const std::map<PeerId, UdpEndpoint>& peers) {
  for (auto it = sent_.begin(); it != sent_.end();) {
    it = peers.count(it->first) ? std::next(it) : sent_.erase(it);
  }
  for (const auto& [id, endpoint] : peers_) {
    if (!peers.count(id)) replay_.forget(id);
  }
  peers_ = peers;
  peers_.erase(settings_.self);
}

double TileExchange::quantum() const {
  if (settings_.encoding == protocol::TileEncoding::Raw) return 0;
  return protocol::Quantisation{settings_.bits, settings_.scale, std::nullopt}.quantum();
}

protocol::PacketHeader TileExchange::header(std::uint64_t step, double time) {
  protocol::PacketHeader h;
  h.session = settings_.session;
  h.sender = settings_.self;
  h.counter = ++counter_;
  h.sequence = sequence_++;
  h.step = step;
  h.time = time;
  return h;
}

void TileExchange::transmit(const UdpEndpoint& to, const std::vector<std::byte>& datagram) {
  ++counters_.datagramsSent;
  counters_.bytesSent += datagram.size();
  if (faults_) {
    faults_->send(to, datagram, std::chrono::steady_clock::now());
  } else {
    socket_.sendTo(to, datagram);  // a failure is counted by the socket; UDP promises nothing more
  }
}

bool TileExchange::sendField(PeerId to, const protocol::TileId& tile, Field field, std::span<const double> values,
                             std::uint64_t step, double time, Mode mode) {
  const auto peer = peers_.find(to);
  if (peer == peers_.end()) return false;
  const bool coarse = tile.depth != tileDepth_;
  const auto counter = counter_;
  const auto sequence = sequence_;
  protocol::Packet packet;
  packet.header = header(step, time);
  std::optional<protocol::TilePayload> payload;
  std::vector<double> reconstruction;  // what the receiver will hold: the base of the next delta
  Sent& sent = sent_[to][key(tile, field)];
  bool isDelta = false;
  if (mode == Mode::Replicate && settings_.encoding == protocol::TileEncoding::Quantised) {
    protocol::Quantisation q{settings_.bits, settings_.scale, std::nullopt};
    const std::vector<double>* base = nullptr;
    if (settings_.delta && sent.acked) base = find(sent.history, *sent.acked);
    if (base) {
      q.baseStep = *sent.acked;
      payload = protocol::quantise(tile, field, values, q, *base);
      isDelta = payload.has_value();
    }
    if (!payload) {
      q.baseStep.reset();
      payload = protocol::quantise(tile, field, values, q);
    }
    if (payload) {
      reconstruction.resize(values.size());
      const std::span<const double> b = isDelta ? std::span<const double>(*base) : std::span<const double>();
      if (protocol::reconstruct(*payload, b, reconstruction) != protocol::DropReason::none) payload.reset();
    }
  }
  if (!payload && !coarse) {  // raw: lockstep, the scene's choice, or a state quantisation cannot code
    payload = protocol::TilePayload{tile, field, protocol::Encoding::raw, std::vector<double>(values.begin(), values.end()), {}, {}};
    reconstruction = payload->values;
    isDelta = false;
  }
  std::optional<std::vector<std::byte>> datagram;
  if (payload) {
    packet.body = std::move(*payload);
    datagram = protocol::encodePacket(key_, packet, protocol::EncodeOptions{settings_.compress});
  }
  if (!datagram) {
    if (coarse) {  // no trace: the caller sends the children
      counter_ = counter;
      sequence_ = sequence;
    } else {
      ++counters_.encodeFailures;
    }
    return false;
  }
  const bool raw = std::get<protocol::TilePayload>(packet.body).encoding == protocol::Encoding::raw;
  if (!raw) {
    for (std::size_t i = 0; i < values.size(); ++i) {
      counters_.largestSentError = std::max(counters_.largestSentError, std::abs(reconstruction[i] - values[i]));
    }
  }
  remember(sent.history, step, std::move(reconstruction));
  if (raw) ++counters_.raws;
  else if (isDelta) ++counters_.deltas;
  else ++counters_.keyFrames;
  if (coarse) ++counters_.coarse;
  counters_.tilesSent += coarse ? coarse_.at(tile.code()).parts.size() : 1;
  transmit(peer->second, *datagram);
  if (mode == Mode::Reliable) {
    pending_[{to, key(tile, field), step, protocol::AckKind::tileState}] = Pending{std::move(packet), protocol::EncodeOptions{settings_.compress}, std::chrono::steady_clock::now()};
  }
  return true;
}

void TileExchange::sendCoarsest(PeerId to, const protocol::TileId& tile, Field field, std::span<const double> all,
                                std::uint64_t step, double time, const std::map<std::uint32_t, std::size_t>& under) {
  const auto wanted = under.find(tile.code());
  if (wanted == under.end()) return;  // nothing under it is being sent
  if (tile.depth == tileDepth_) {
    const auto& nodes = owned_.at(tile.code());
    scratch_.resize(nodes.size());
    for (std::size_t i = 0; i < nodes.size(); ++i) scratch_[i] = all[nodes[i]];
    sendField(to, tile, field, scratch_, step, time, Mode::Replicate);
    return;
  }
  const Coarse& c = coarse_.at(tile.code());
  if (wanted->second == c.parts.size()) {
    scratch_.resize(c.nodes.size());
    for (std::size_t i = 0; i < c.nodes.size(); ++i) scratch_[i] = all[c.nodes[i]];
    if (sendField(to, tile, field, scratch_, step, time, Mode::Replicate)) return;
  }
  for (const auto& child : tree_.children(tile)) sendCoarsest(to, child, field, all, step, time, under);
}

void TileExchange::sendHandoff(std::span<const protocol::TileId> tiles, std::span<const double> x, std::span<const double> v,
                               std::uint64_t step, double time, std::uint64_t planVersion, PeerId to) {
  const std::size_t n = tree_.grid().distinctNodeCount();
  if (x.size() != n || v.size() != n) throw std::invalid_argument("TileExchange::sendHandoff: x and v need " + std::to_string(n) + " entries");
  const auto peer = peers_.find(to);
  if (peer == peers_.end()) return;
  for (const auto& tile : tiles) {
    const auto nodes = owned_.find(tile.code());
    if (nodes == owned_.end()) throw std::invalid_argument("TileExchange::sendHandoff: a tile not of the plan's depth");
    for (const Field field : {Field::x, Field::v}) {
      const std::span<const double> all = field == Field::x ? x : v;
      protocol::HandoffPayload handoff;
      handoff.planVersion = planVersion;
      handoff.state = protocol::TilePayload{tile, field, protocol::Encoding::raw, {}, {}, {}};
      for (const auto id : nodes->second) handoff.state.values.push_back(all[id]);
      protocol::Packet packet;
      packet.header = header(step, time);
      packet.body = std::move(handoff);
      const auto datagram = protocol::encodePacket(key_, packet);
      if (!datagram) {
        ++counters_.encodeFailures;
        continue;
      }
      ++counters_.handoffsSent;
      transmit(peer->second, *datagram);
      pending_[{to, key(tile, field), step, protocol::AckKind::handoff}] = Pending{std::move(packet), {}, std::chrono::steady_clock::now()};
    }
  }
}

void TileExchange::sendProposal(const protocol::ProposalPayload& proposal, std::uint64_t step, double time, PeerId to) {
  const auto peer = peers_.find(to);
  if (peer == peers_.end()) return;
  protocol::Packet packet;
  packet.header = header(step, time);
  packet.body = proposal;
  const auto datagram = protocol::encodePacket(key_, packet);
  if (!datagram) {
    ++counters_.encodeFailures;
    return;
  }
  ++counters_.proposalsSent;
  transmit(peer->second, *datagram);
  const auto [tile, field] = protocol::proposalAckTile(proposal.subject);
  pending_[{to, key(tile, field), proposal.id, protocol::AckKind::proposal}] =
      Pending{std::move(packet), {}, std::chrono::steady_clock::now()};
}

std::map<PeerId, std::uint64_t> TileExchange::proposals(protocol::ProposalSubject subject, std::uint64_t id) const {
  const auto found = proposals_.find({subject, id});
  return found == proposals_.end() ? std::map<PeerId, std::uint64_t>{} : found->second;
}

std::vector<protocol::Poke> TileExchange::takeProposedPokes() { return std::exchange(proposedPokes_, {}); }

std::vector<std::pair<std::uint64_t, protocol::Poke>> TileExchange::takePokesInForce() { return std::exchange(pokesInForce_, {}); }

std::size_t TileExchange::unacknowledgedProposals(PeerId to) const {
  return std::size_t(std::count_if(pending_.begin(), pending_.end(), [&](const auto& p) {
    return std::get<0>(p.first) == to && std::get<3>(p.first) == protocol::AckKind::proposal;
  }));
}

std::size_t TileExchange::retransmit(std::chrono::steady_clock::duration after) {
  const auto now = std::chrono::steady_clock::now();
  std::size_t count = 0;
  for (auto it = pending_.begin(); it != pending_.end();) {
    const auto peer = peers_.find(std::get<0>(it->first));
    if (peer == peers_.end()) {  // gone from the session: nobody to wait for
      it = pending_.erase(it);
      continue;
    }
    if (now - it->second.sentAt >= after) {
      // Sealed again under a new counter, never the same bytes: a copy that came after the
      // receiver's replay window moved past the first (a loss, then hundreds of datagrams)
      // would be refused as a replay, and the state never taken. A receiver that took the
      // first copy finds this one stale and acknowledges it again.
      Pending& pending = it->second;
      pending.packet.header.counter = ++counter_;
      pending.packet.header.sequence = sequence_++;
      if (const auto datagram = protocol::encodePacket(key_, pending.packet, pending.options)) {
        transmit(peer->second, *datagram);
        ++counters_.retransmissions;
        ++count;
      } else {
        ++counters_.encodeFailures;
      }
      pending.sentAt = now;
    }
    ++it;
  }
  return count;
}

std::size_t TileExchange::unacknowledged() const { return pending_.size(); }

void TileExchange::send(std::span<const protocol::TileId> tiles, std::span<const double> x, std::span<const double> v,
                        std::uint64_t step, double time, Mode mode, std::optional<PeerId> to) {
  const std::size_t n = tree_.grid().distinctNodeCount();
  if (x.size() != n || (!v.empty() && v.size() != n)) {
    throw std::invalid_argument("TileExchange::send: x and v need " + std::to_string(n) + " entries");
  }
  for (const auto& tile : tiles) {
    if (!owned_.count(tile.code())) throw std::invalid_argument("TileExchange::send: a tile not of the plan's depth");
  }
  if (mode == Mode::Replicate && settings_.encoding == protocol::TileEncoding::Quantised && settings_.merge &&
      mergeDepth_ < tileDepth_) {
    // The wanted plan tiles under each coarse tile, and the coarsest tiles to start from.
    std::map<std::uint32_t, std::size_t> under;
    std::vector<protocol::TileId> tops;
    for (const auto& tile : tiles) {
      if (!under.emplace(tile.code(), 1).second) continue;  // named twice: sent once
      protocol::TileId t = tile;
      while (t.depth > mergeDepth_) {
        t = *tree_.parent(t);
        ++under[t.code()];
      }
      if (under[t.code()] == 1) tops.push_back(t);
    }
    for (const Field field : {Field::x, Field::v}) {
      const std::span<const double> all = field == Field::x ? x : v;
      if (all.empty()) continue;
      for (const auto& top : tops) {
        if (to) {
          sendCoarsest(*to, top, field, all, step, time, under);
          continue;
        }
        for (const auto& [peer, endpoint] : peers_) sendCoarsest(peer, top, field, all, step, time, under);
      }
    }
    return;
  }
  for (const auto& tile : tiles) {
    const auto nodes = owned_.find(tile.code());
    for (const Field field : {Field::x, Field::v}) {
      const std::span<const double> all = field == Field::x ? x : v;
      if (all.empty()) continue;
      scratch_.resize(nodes->second.size());
      for (std::size_t i = 0; i < nodes->second.size(); ++i) scratch_[i] = all[nodes->second[i]];
      if (to) {
        sendField(*to, tile, field, scratch_, step, time, mode);
        continue;
      }
      for (const auto& [peer, endpoint] : peers_) sendField(peer, tile, field, scratch_, step, time, mode);
    }
  }
}

void TileExchange::handle(const UdpEndpoint& from, std::span<const std::byte> bytes, std::span<double> x, std::span<double> v,
                          const Filter& filter, std::vector<TileArrival>& arrivals,
                          std::map<PeerId, std::vector<protocol::AckEntry>>& acks) {
  // Peers are known by id (authenticated), not by address: NAT and restarts move addresses. The
  // address only meters the sender, before anything is decoded.
  ++counters_.datagramsReceived;
  counters_.bytesReceived += bytes.size();
  if (!rate_.admit(from, std::chrono::steady_clock::now())) {
    ++counters_.rateLimited;
    return;
  }
  protocol::DecodeResult decoded = protocol::decodePacket(key_, settings_.session, bytes);
  if (!decoded) {
    ++counters_.dropped[std::min<std::size_t>(std::size_t(decoded.reason), counters_.dropped.size() - 1)];
    return;
  }
  const protocol::PacketHeader& h = decoded.packet.header;
  if (h.sender == settings_.self || !peers_.count(h.sender)) {
    ++counters_.strangers;
    return;
  }
  if (!replay_.wouldAccept(h.sender, h.counter)) {
    // A copy seen before (a duplicate on the path), or one too old to tell: never acknowledged,
    // since it may never have been taken. A Reliable sender's retransmissions carry new counters.
    ++counters_.replays;
    return;
  }
  if (auto* ack = std::get_if<protocol::AckPayload>(&decoded.packet.body)) {
    ++counters_.acksReceived;
    auto& mine = sent_[h.sender];
    for (const auto& entry : ack->entries) {
      pending_.erase({h.sender, key(entry.tile, entry.field), entry.step, entry.kind});
      if (entry.kind != protocol::AckKind::tileState) continue;
      Sent& sent = mine[key(entry.tile, entry.field)];
      if (!sent.acked || entry.step > *sent.acked) sent.acked = entry.step;
    }
    return;
  }
  if (const auto* proposal = std::get_if<protocol::ProposalPayload>(&decoded.packet.body)) {
    ++counters_.proposalsReceived;
    const auto [ackTile, ackField] = protocol::proposalAckTile(proposal->subject);
    acks[h.sender].push_back(protocol::AckEntry{ackTile, ackField, proposal->id, protocol::AckKind::proposal});
    replay_.accept(h.sender, h.counter);
    if (proposal->subject == protocol::ProposalSubject::pokeInForce) {
      if (pokesInForce_.size() < kMaxProposals) pokesInForce_.emplace_back(proposal->id, *proposal->poke);  // the taker dedups
      return;
    }
    const ProposalKey subject{proposal->subject, proposal->id};
    auto [entry, fresh] = proposals_.try_emplace(subject);
    if (fresh) {
      proposalOrder_.push_back(subject);
      if (proposal->poke) proposedPokes_.push_back(*proposal->poke);
      while (proposalOrder_.size() > kMaxProposals) {
        proposals_.erase(proposalOrder_.front());
        proposalOrder_.pop_front();
      }
    }
    entry->second.emplace(h.sender, proposal->step);  // the newest is never evicted; a retransmission says the same
    return;
  }
  protocol::TilePayload* payload = nullptr;
  std::optional<std::uint64_t> handoffPlan;
  if (auto* tile = std::get_if<protocol::TilePayload>(&decoded.packet.body)) payload = tile;
  if (auto* handoff = std::get_if<protocol::HandoffPayload>(&decoded.packet.body)) {
    payload = &handoff->state;
    handoffPlan = handoff->planVersion;
  }
  if (!payload) return;
  const auto nodes = owned_.find(payload->tile.code());
  const auto coarse = coarse_.find(payload->tile.code());
  const bool fits = nodes != owned_.end() ? nodes->second.size() == payload->count()
                    : coarse != coarse_.end() && !handoffPlan && payload->encoding == protocol::Encoding::quantised &&
                          coarse->second.nodes.size() == payload->count();
  if (!fits) {  // not a tile of this plan (nor a quantised coarse one), or not its node count
    ++counters_.dropped[std::size_t(protocol::DropReason::countOutOfRange)];
    return;
  }
  if (consider(h, *payload, handoffPlan, x, v, filter, arrivals, acks, false) != Taken::no) replay_.accept(h.sender, h.counter);
}

TileExchange::Taken TileExchange::consider(const protocol::PacketHeader& h, protocol::TilePayload& payload,
                                           std::optional<std::uint64_t> handoffPlan, std::span<double> x, std::span<double> v,
                                           const Filter& filter, std::vector<TileArrival>& arrivals,
                                           std::map<PeerId, std::vector<protocol::AckEntry>>& acks, bool aside) {
  if (payload.tile.depth != tileDepth_) return considerCoarse(h, payload, x, v, filter, arrivals, acks);  // checked on arrival
  const std::vector<protocol::DistinctId>& nodes = owned_.at(payload.tile.code());
  const bool raw = payload.encoding == protocol::Encoding::raw;
  const TileArrival arrival{h.sender, payload.tile, payload.field, h.step, h.time, handoffPlan, raw};
  const protocol::AckEntry ackEntry{payload.tile, payload.field, h.step,
                                    handoffPlan ? protocol::AckKind::handoff : protocol::AckKind::tileState};
  const Verdict verdict = filter ? filter(arrival, payload.encoding) : Verdict::Apply;
  if (verdict == Verdict::Defer) {
    if (aside) return Taken::aside;
    // Exact states (a lockstep ghost one step ahead, a hand-off under a plan still on its way)
    // wait here, acknowledged, so their sender need not send them again. A quantised one could
    // not: its ack would make it a delta base before this peer holds it.
    if (payload.encoding == protocol::Encoding::raw && aside_.size() < kMaxAside) {
      aside_.push_back(Aside{h, std::move(payload), handoffPlan});
      ++counters_.heldAside;
      acks[h.sender].push_back(ackEntry);
      return Taken::aside;
    }
    ++counters_.deferred;  // not taken, not counted as seen: its sender sends it again
    return Taken::no;
  }
  if (verdict == Verdict::Ignore) return Taken::yes;
  if (verdict == Verdict::Skip) {
    acks[h.sender].push_back(ackEntry);
    return Taken::yes;
  }
  if (handoffPlan) {  // the exact state, whatever is held: written, acknowledged, remembered apart
    const std::span<double> into = payload.field == Field::x ? x : v;
    if (!into.empty()) {
      for (std::size_t i = 0; i < payload.values.size(); ++i) into[nodes[i]] = payload.values[i];
    }
    handoffs_[key(payload.tile, payload.field)] = arrival;
    ++counters_.handoffsReceived;
    arrivals.push_back(arrival);
    acks[h.sender].push_back(ackEntry);
    return Taken::yes;
  }
  Held& held = held_[key(payload.tile, payload.field)];
  const bool haveAny = !held.last.empty();
  const bool sameSender = haveAny && h.sender == held.arrival.sender;
  // One step sent twice, as a quantised replica and as an exact lockstep ghost (a sender
  // replicates and sends ghosts at the same step): the exact values are the state, whichever
  // came first, and the delta base is the newest content, as the sender's is.
  const bool otherEncoding = sameSender && h.step == held.arrival.step && raw != held.arrival.exact;
  if (sameSender && h.step <= held.arrival.step && !otherEncoding) {
    ++counters_.stale;
    // Raw: so a Reliable sender stops sending it. Quantised: not held, so it must not become a
    // delta base (one sender never sends a replicated state twice).
    if (raw) acks[h.sender].push_back(ackEntry);
    return Taken::yes;
  }
  std::vector<double> values;
  if (!reconstruct(held, h, payload, values)) return Taken::yes;
  if (!otherEncoding || raw) apply(arrival, values, x, v, arrivals);  // a quantised copy never replaces the exact state
  remember(held.history, h.step, std::move(values));
  acks[h.sender].push_back(ackEntry);
  return Taken::yes;
}

bool TileExchange::reconstruct(const Held& held, const protocol::PacketHeader& h, const protocol::TilePayload& payload,
                               std::vector<double>& values) {
  std::span<const double> base;
  if (payload.encoding == protocol::Encoding::quantised && payload.quantisation.baseStep) {
    const std::vector<double>* found = find(held.history, *payload.quantisation.baseStep);
    if (!found || held.arrival.sender != h.sender) {
      ++counters_.missingBase;
      return false;
    }
    base = *found;
  }
  values.resize(payload.count());
  const protocol::DropReason result = protocol::reconstruct(payload, base, values);
  if (result != protocol::DropReason::none) {
    ++counters_.dropped[std::size_t(result)];
    return false;
  }
  return true;
}

void TileExchange::apply(const TileArrival& arrival, std::span<const double> values, std::span<double> x, std::span<double> v,
                         std::vector<TileArrival>& arrivals) {
  const std::vector<protocol::DistinctId>& nodes = owned_.at(arrival.tile.code());
  Held& held = held_[key(arrival.tile, arrival.field)];
  const std::span<double> into = arrival.field == Field::x ? x : v;
  if (!into.empty()) {
    for (std::size_t i = 0; i < values.size(); ++i) into[nodes[i]] = values[i];
  }
  if (!held.last.empty() && held.arrival.sender != arrival.sender) {  // a new owner: its states only
    held.history.clear();
    held.previous.clear();
    held.before.reset();
  } else if (!held.last.empty() && arrival.step != held.arrival.step) {  // the same step exactly: it replaces `last` only
    held.before = std::pair{held.arrival.step, held.arrival.time};
    held.previous.swap(held.last);
  }
  held.last.assign(values.begin(), values.end());
  held.arrival = arrival;
  ++counters_.tilesApplied;
  arrivals.push_back(arrival);
}

TileExchange::Taken TileExchange::considerCoarse(const protocol::PacketHeader& h, const protocol::TilePayload& payload,
                                                 std::span<double> x, std::span<double> v, const Filter& filter,
                                                 std::vector<TileArrival>& arrivals,
                                                 std::map<PeerId, std::vector<protocol::AckEntry>>& acks) {
  const Coarse& c = coarse_.at(payload.tile.code());
  Held& held = held_[key(payload.tile, payload.field)];
  const bool haveAny = !held.history.empty();
  if (haveAny && h.step <= held.arrival.step && h.sender == held.arrival.sender) {
    ++counters_.stale;  // not acknowledged: not held, so never a delta base
    return Taken::yes;
  }
  std::vector<double> values;
  if (!reconstruct(held, h, payload, values)) return Taken::yes;
  for (std::size_t i = 0; i < c.parts.size(); ++i) {
    const TileArrival part{h.sender, c.parts[i], payload.field, h.step, h.time, std::nullopt};
    if (filter && filter(part, payload.encoding) != Verdict::Apply) continue;
    const Held* mine = nullptr;
    if (const auto found = held_.find(key(part.tile, part.field)); found != held_.end()) mine = &found->second;
    if (mine && !mine->last.empty() && mine->arrival.sender == h.sender && mine->arrival.step >= h.step) continue;  // it came alone, newer
    apply(part, std::span<const double>(values).subspan(c.offsets[i], c.offsets[i + 1] - c.offsets[i]), x, v, arrivals);
  }
  if (haveAny && held.arrival.sender != h.sender) held.history.clear();  // a new owner: its bases only
  remember(held.history, h.step, std::move(values));
  held.arrival = TileArrival{h.sender, payload.tile, payload.field, h.step, h.time, std::nullopt};
  acks[h.sender].push_back(protocol::AckEntry{payload.tile, payload.field, h.step, protocol::AckKind::tileState});
  return Taken::yes;
}

std::vector<TileArrival> TileExchange::receive(std::span<double> x, std::span<double> v, const Filter& filter) {
  const std::size_t n = tree_.grid().distinctNodeCount();
  if ((!x.empty() && x.size() != n) || (!v.empty() && v.size() != n)) {
    throw std::invalid_argument("TileExchange::receive: x and v need " + std::to_string(n) + " entries (or none)");
  }
  if (faults_) faults_->pump(std::chrono::steady_clock::now());
  std::vector<TileArrival> arrivals;
  std::map<PeerId, std::vector<protocol::AckEntry>> acks;
  // What waited aside first, in the order it came: the filter may take it now. Each was
  // acknowledged when it was set aside: no second ack.
  std::map<PeerId, std::vector<protocol::AckEntry>> acknowledged;
  for (std::size_t i = 0, count = aside_.size(); i < count; ++i) {
    Aside a = std::move(aside_.front());
    aside_.pop_front();
    if (!peers_.count(a.header.sender)) continue;  // its sender left the session
    if (consider(a.header, a.payload, a.handoffPlan, x, v, filter, arrivals, acknowledged, true) == Taken::aside) {
      aside_.push_back(std::move(a));
    }
  }
  socket_.receive([&](const UdpEndpoint& from, std::span<const std::byte> bytes) { handle(from, bytes, x, v, filter, arrivals, acks); });
  for (auto& [peer, entries] : acks) {
    const auto endpoint = peers_.find(peer);
    if (endpoint == peers_.end()) continue;
    for (std::size_t first = 0; first < entries.size(); first += protocol::kMaxAckEntries) {
      protocol::Packet packet;
      packet.header = header(0, 0);
      protocol::AckPayload ack;
      const std::size_t last = std::min(entries.size(), first + protocol::kMaxAckEntries);
      ack.entries.assign(entries.begin() + std::ptrdiff_t(first), entries.begin() + std::ptrdiff_t(last));
      packet.body = std::move(ack);
      if (const auto datagram = protocol::encodePacket(key_, packet)) {
        ++counters_.acksSent;
        transmit(endpoint->second, *datagram);
      } else {
        ++counters_.encodeFailures;
      }
    }
  }
  return arrivals;
}

std::optional<std::vector<double>> TileExchange::rateOfChange(const protocol::TileId& tile, Field field) const {
  const auto held = held_.find(key(tile, field));
  if (held == held_.end() || !held->second.before) return std::nullopt;
  const Held& h = held->second;
  const double dt = h.arrival.time - h.before->second;
  if (h.last.empty() || h.last.size() != h.previous.size() || !(dt > 0)) return std::nullopt;
  std::vector<double> rate(h.last.size());
  for (std::size_t i = 0; i < rate.size(); ++i) rate[i] = (h.last[i] - h.previous[i]) / dt;
  return rate;
}

std::optional<TileArrival> TileExchange::latestHandoff(const protocol::TileId& tile, Field field) const {
  const auto found = handoffs_.find(key(tile, field));
  if (found == handoffs_.end()) return std::nullopt;
  return found->second;
}

std::optional<TileArrival> TileExchange::latest(const protocol::TileId& tile, Field field) const {
  const auto held = held_.find(key(tile, field));
  if (held == held_.end() || held->second.last.empty()) return std::nullopt;
  return held->second.arrival;
}

}  // namespace membrane::net
