#include "membrane/control/control_channel.hpp"

#include <algorithm>
#include <deque>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <utility>

#include "membrane/protocol/json_fields.hpp"
#include "reconnecting_socket.hpp"
#include "url.hpp"

namespace membrane::control {

namespace jf = protocol::json_fields;
using nlohmann::json;

namespace {

using detail::excerpt;

ControlEvent errorEvent(std::string message, json raw = nullptr) {
  ControlEvent event;
  event.kind = ControlEvent::Kind::Error;
  event.message = std::move(message);
  event.json = std::move(raw);
  return event;
}

/// A text message of the control WebSocket as an event; never throws (ControlMessage in
/// server/api/openapi.yaml). Messages with a `seq` are the session's events (a logged `poke` among
/// them, which is not this peer's to apply: the ControlPoke without seq is).
ControlEvent parseControlMessage(std::string_view text, PeerId self) {
  json message = json::parse(text.begin(), text.end(), nullptr, false);
  if (message.is_discarded()) return errorEvent("the coordinator sent a message that is not JSON: " + excerpt(text));
  if (!message.is_object() || !message.contains("type") || !message["type"].is_string()) {
    return errorEvent("the coordinator sent a message without a \"type\": " + excerpt(text), std::move(message));
  }
  const std::string type = message["type"].get<std::string>();
  ControlEvent event;
  try {
    if (message.contains("seq")) {
      event.kind = ControlEvent::Kind::SessionEvent;
    } else if (type == "hello") {
      event.kind = ControlEvent::Kind::Hello;
      jf::ObjectReader object(message, "hello");
      event.peerId = static_cast<PeerId>(jf::readInteger(object.required("peer_id"), object.pathOf("peer_id"), 1,
                                                         std::numeric_limits<PeerId>::max()));
      if (event.peerId != self) {
        std::string text = "hello.peer_id: " + std::to_string(event.peerId) + " is not this peer (" + std::to_string(self) + ")";
        return errorEvent(std::move(text), std::move(message));
      }
      event.partition = protocol::partitionPlanFromJson(object.required("partition"), object.pathOf("partition"));
    } else if (type == "partition") {
      event.kind = ControlEvent::Kind::Partition;
      jf::ObjectReader object(message, "partition");
      event.partition = protocol::partitionPlanFromJson(object.required("partition"), object.pathOf("partition"));
    } else if (type == "poke") {
      event.kind = ControlEvent::Kind::Poke;
      jf::ObjectReader object(message, "poke");
      event.poke = protocol::pokeFromJson(object.required("poke"), object.pathOf("poke"));
    } else if (type == "dropped") {
      event.kind = ControlEvent::Kind::Dropped;
      jf::ObjectReader object(message, "dropped");
      event.count = static_cast<std::uint64_t>(
          jf::readInteger(object.required("count"), object.pathOf("count"), 1, std::numeric_limits<std::int64_t>::max()));
    } else if (type == "error") {
      jf::ObjectReader object(message, "error");
      // The text first: the JSON is moved into the event after.
      std::string text = "the coordinator refused a message of this peer: " +
                         excerpt(jf::readString(object.required("message"), object.pathOf("message")));
      return errorEvent(std::move(text), std::move(message));
    } else {
      // A message type this peer does not know (a newer coordinator): kept as JSON.
      event.kind = ControlEvent::Kind::SessionEvent;
    }
  } catch (const std::exception& fault) {
    std::string text = "the coordinator sent a malformed " + type + " message: " + excerpt(fault.what(), 200);
    return errorEvent(std::move(text), std::move(message));
  }
  event.json = std::move(message);
  return event;
}

}  // namespace

struct ControlChannel::Impl {
  ControlChannelOptions options;
  mutable std::mutex mutex;
  std::deque<ControlEvent> events;
  // IMPORTANT: last, so that its thread (which calls push) stops before the queue goes.
  std::unique_ptr<detail::ReconnectingSocket> socket;

  void push(ControlEvent event) {
    std::lock_guard lock(mutex);
    events.push_back(std::move(event));
    while (events.size() > std::max<std::size_t>(options.queueLimit, 1)) events.pop_front();
  }
};

ControlChannel::ControlChannel(std::string_view coordinatorUrl, std::string sessionId, PeerId peer, std::string peerToken,
                               ControlChannelOptions options)
    : impl_(std::make_shared<Impl>()) {
  Impl& m = *impl_;
  m.options = options;
  detail::SocketHandlers handlers;
  handlers.onMessage = [&m, peer](std::string text, bool) { m.push(parseControlMessage(text, peer)); };
  handlers.onRefused = [&m](unsigned status, std::string message, json body) {
    ControlEvent event = errorEvent(std::move(message), std::move(body));
    event.status = status;
    m.push(std::move(event));
  };
  handlers.onDisconnected = [&m](std::string message) {
    ControlEvent event;
    event.kind = ControlEvent::Kind::Disconnected;
    event.message = std::move(message);
    m.push(std::move(event));
  };
  m.socket = detail::peerSocket(coordinatorUrl, sessionId, peer, std::move(peerToken), "control", "control connection", options,
                                std::move(handlers));
}

ControlChannel::~ControlChannel() { impl_->socket.reset(); }

std::vector<ControlEvent> ControlChannel::poll() {
  std::lock_guard lock(impl_->mutex);
  std::vector<ControlEvent> out(std::make_move_iterator(impl_->events.begin()), std::make_move_iterator(impl_->events.end()));
  impl_->events.clear();
  return out;
}

bool ControlChannel::sendHeartbeat(const json& stats) {
  if (!stats.is_null() && !stats.is_object()) throw std::invalid_argument("heartbeat stats must be an object of numbers, or null");
  json message = {{"type", "heartbeat"}};
  if (!stats.is_null()) message["stats"] = stats;
  return impl_->socket->send(message.dump(), false);
}

bool ControlChannel::connected() const { return impl_->socket->connected(); }

std::uint64_t ControlChannel::reconnects() const { return impl_->socket->reconnects(); }

std::string ControlChannel::lastError() const { return impl_->socket->lastError(); }

}  // namespace membrane::control
