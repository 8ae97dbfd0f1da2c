#pragma once
// The rendering peer's frame upload WebSocket (server/api/openapi.yaml,
// /sessions/{id}/peers/{peer}/frames): the coordinator says which views observers watch
// ({"type": "views"}, on every change, [] when nobody watches), when a view's frame was taken by
// an observer ({"type": "taken"}: the renderer keeps few frames of a view in flight, so it draws
// as fast as the fastest observer takes), and forwards picks (a click on a frame) to ray-cast;
// the peer sends frames (protocol/frame.hpp's binary message). Its own thread, reconnecting by
// itself as the control channel does; the peer's loop takes what arrived without blocking.

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "membrane/control/coordinator_client.hpp"
#include "membrane/protocol/frame.hpp"

namespace membrane::control {

struct WatchedView {
  std::uint64_t id = 0;  // the coordinator's; frames carry it
  protocol::View view;
  friend bool operator==(const WatchedView&, const WatchedView&) = default;
};

/// A click on a frame of `view` at pixel (x, y) from its top left: poke there.
struct PickRequest {
  std::uint64_t id = 0;
  protocol::View view;
  double x = 0, y = 0;
  double forceNewtons = 0, radius = 0, durationSeconds = 0;
};

struct FrameChannelOptions {
  std::chrono::milliseconds timeout{5000};
  std::chrono::milliseconds initialBackoff{100};
  std::chrono::milliseconds maxBackoff{2000};
  std::size_t sendLimit = 8;  // frames waiting to be written; the oldest go beyond
};

class FrameChannel {
 public:
  /// Starts connecting at once; std::invalid_argument for a bad URL or token.
  FrameChannel(std::string_view coordinatorUrl, std::string sessionId, PeerId peer, std::string peerToken,
               FrameChannelOptions options = {});
  ~FrameChannel();
  FrameChannel(const FrameChannel&) = delete;
  FrameChannel& operator=(const FrameChannel&) = delete;

  /// The views watched, when they changed since the last call (also after a reconnection);
  /// nullopt otherwise. Thread-safe.
  std::optional<std::vector<WatchedView>> takeViews();
  /// The last frame of a view an observer took (0: none yet). Thread-safe.
  std::uint64_t taken(std::uint64_t view) const;
  std::vector<PickRequest> takePicks();
  /// Messages the coordinator sent that could not be understood, refusals and disconnections,
  /// one line each, oldest first. Thread-safe.
  std::vector<std::string> takeProblems();
  /// Queues one frame message; false (dropped) when not connected. Thread-safe.
  bool sendFrame(std::vector<std::byte> frame);
  bool connected() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace membrane::control
