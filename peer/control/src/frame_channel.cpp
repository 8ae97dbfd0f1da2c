#include "membrane/control/frame_channel.hpp"

#include <deque>
#include <mutex>
#include <stdexcept>

#include "membrane/protocol/json_fields.hpp"
#include "reconnecting_socket.hpp"
#include "url.hpp"

namespace membrane::control {

namespace jf = protocol::json_fields;
using nlohmann::json;

struct FrameChannel::Impl {
  mutable std::mutex mutex;
  std::optional<std::vector<WatchedView>> views;
  std::map<std::uint64_t, std::uint64_t> taken;
  std::deque<PickRequest> picks;
  std::deque<std::string> problems;
  // IMPORTANT: last, so that its thread (which calls onMessage) stops before the state goes.
  std::unique_ptr<detail::ReconnectingSocket> socket;

  void problem(std::string line) {
    std::lock_guard lock(mutex);
    problems.push_back(std::move(line));
    while (problems.size() > 64) problems.pop_front();
  }

  // A message of the coordinator (FrameUploadMessage in openapi.yaml); hostile input, never throws.
  void onMessage(const std::string& text, bool binary) {
    if (binary) return problem("the coordinator sent a binary message on the frame connection");
    const json message = json::parse(text, nullptr, false);
    if (message.is_discarded() || !message.is_object() || !message.contains("type") || !message["type"].is_string()) {
      return problem("the coordinator sent a message that is not a typed JSON object: " + detail::excerpt(text));
    }
    const std::string type = message["type"];
    try {
      jf::ObjectReader object(message, type);
      object.required("type");
      if (type == "views") {
        std::vector<WatchedView> list;
        const json& array = jf::readArray(object.required("views"), object.pathOf("views"));
        for (std::size_t i = 0; i < array.size(); ++i) {
          const std::string path = jf::indexPath(object.pathOf("views"), i);
          jf::ObjectReader entry(array[i], path);
          WatchedView v;
          v.id = std::uint64_t(jf::readInteger(entry.required("id"), entry.pathOf("id"), 1, std::numeric_limits<std::int64_t>::max()));
          v.view = protocol::viewFromJson(entry.required("view"), entry.pathOf("view"));
          entry.finish();
          list.push_back(v);
        }
        object.finish();
        std::lock_guard lock(mutex);
        views = std::move(list);
        std::map<std::uint64_t, std::uint64_t> kept;  // forget views nobody watches
        for (const auto& v : *views) kept[v.id] = taken[v.id];
        taken = std::move(kept);
      } else if (type == "taken") {
        const auto view = std::uint64_t(jf::readInteger(object.required("view"), object.pathOf("view"), 1, std::numeric_limits<std::int64_t>::max()));
        const auto frame = std::uint64_t(jf::readInteger(object.required("frame"), object.pathOf("frame"), 0, std::numeric_limits<std::int64_t>::max()));
        object.finish();
        std::lock_guard lock(mutex);
        if (auto found = taken.find(view); found != taken.end()) found->second = std::max(found->second, frame);
      } else if (type == "pick") {
        PickRequest p;
        p.id = std::uint64_t(jf::readInteger(object.required("pick"), object.pathOf("pick"), 1, std::numeric_limits<std::int64_t>::max()));
        p.view = protocol::viewFromJson(object.required("view"), object.pathOf("view"));
        p.x = jf::readNumber(object.required("x"), object.pathOf("x"));
        p.y = jf::readNumber(object.required("y"), object.pathOf("y"));
        p.forceNewtons = jf::readNumber(object.required("force_n"), object.pathOf("force_n"));
        p.radius = jf::readPositive(object.required("radius_m"), object.pathOf("radius_m"), false);
        p.durationSeconds = jf::readPositive(object.required("duration_s"), object.pathOf("duration_s"), true);
        object.finish();
        std::lock_guard lock(mutex);
        picks.push_back(p);
        while (picks.size() > 64) picks.pop_front();
      } else if (type == "error") {
        problem("the coordinator refused a frame: " + detail::excerpt(message.value("message", std::string()), 200));
      }
      // Other types (a newer coordinator's): ignored.
    } catch (const std::exception& fault) {
      problem("the coordinator sent a malformed " + type + " message: " + detail::excerpt(fault.what(), 200));
    }
  }
};

FrameChannel::FrameChannel(std::string_view coordinatorUrl, std::string sessionId, PeerId peer, std::string peerToken,
                           FrameChannelOptions options)
    : impl_(std::make_shared<Impl>()) {
  Impl& m = *impl_;
  detail::SocketHandlers handlers;
  handlers.onMessage = [&m](std::string text, bool binary) { m.onMessage(text, binary); };
  handlers.onRefused = [&m](unsigned, std::string message, json) { m.problem(std::move(message)); };
  handlers.onDisconnected = [&m](std::string message) {
    m.problem(std::move(message));
    std::lock_guard lock(m.mutex);
    m.views = std::vector<WatchedView>{};  // until the coordinator says again
  };
  m.socket = detail::peerSocket(coordinatorUrl, sessionId, peer, std::move(peerToken), "frames", "frame connection", options,
                                std::move(handlers));
}

FrameChannel::~FrameChannel() { impl_->socket.reset(); }

std::optional<std::vector<WatchedView>> FrameChannel::takeViews() {
  std::lock_guard lock(impl_->mutex);
  std::optional<std::vector<WatchedView>> out = std::move(impl_->views);
  impl_->views.reset();
  return out;
}

std::uint64_t FrameChannel::taken(std::uint64_t view) const {
  std::lock_guard lock(impl_->mutex);
  const auto found = impl_->taken.find(view);
  return found == impl_->taken.end() ? 0 : found->second;
}

std::vector<PickRequest> FrameChannel::takePicks() {
  std::lock_guard lock(impl_->mutex);
  std::vector<PickRequest> out(impl_->picks.begin(), impl_->picks.end());
  impl_->picks.clear();
  return out;
}

std::vector<std::string> FrameChannel::takeProblems() {
  std::lock_guard lock(impl_->mutex);
  std::vector<std::string> out(impl_->problems.begin(), impl_->problems.end());
  impl_->problems.clear();
  return out;
}

bool FrameChannel::sendFrame(std::vector<std::byte> frame) {
  return impl_->socket->send(std::string(reinterpret_cast<const char*>(frame.data()), frame.size()), true);
}

bool FrameChannel::connected() const { return impl_->socket->connected(); }

}  // namespace membrane::control
