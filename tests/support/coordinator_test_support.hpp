#pragma once
// Shared by the coordinator's tests: requests built in memory, a recording EventSink, a scratch
// data directory, a scene body and a valid .mgrid file.

#include <chrono>
#include <filesystem>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <vector>

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "membrane/api/coordinator.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::api::test {

using nlohmann::json;
namespace bhttp = boost::beast::http;

inline const std::filesystem::path kSourceDir = MEMBRANE_SOURCE_DIR;

/// A fresh directory under the system's temporary one, removed at the end of the test.
class ScratchDir {
 public:
  ScratchDir() {
    std::random_device seed;
    path_ = std::filesystem::temp_directory_path() / ("membrane-coordinator-" + std::to_string(seed()) + std::to_string(seed()));
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline Request makeRequest(bhttp::verb method, const std::string& target, const std::string& body = {},
                           const std::string& token = {}, const std::string& contentType = "application/json") {
  Request request{method, target, 11};
  request.set(bhttp::field::host, "127.0.0.1");
  if (!token.empty()) request.set(bhttp::field::authorization, "Bearer " + token);
  if (!body.empty()) {
    request.set(bhttp::field::content_type, contentType);
    request.body() = body;
  }
  request.prepare_payload();
  return request;
}

inline json bodyOf(const Response& response) { return json::parse(response.body()); }

/// The scene of scenes/sphere.json (level 6), with `heartbeat` as the session's timeout.
/// observe: a viewer renders for observers (the frame upload is refused otherwise).
inline std::string sessionBody(double heartbeat = 2, int level = 6, bool observe = false) {
  json scene = {{"name", "test sphere"},
                {"geometry", {{"source", "sphere"}, {"level", level}}},
                {"levels", {{"physics", level}, {"network", level}, {"render", level}}},
                {"observe", observe}};
  if (observe) scene["peers"] = {{"renderer", "viewer"}};
  return json{{"scene", scene}, {"heartbeat_timeout_s", heartbeat}}.dump();
}

/// Records what the coordinator sends to one WebSocket.
class RecordingSink : public EventSink {
 public:
  void deliver(std::shared_ptr<const std::string> message) override {
    std::lock_guard lock(mutex_);
    messages_.push_back(json::parse(*message));
  }
  void deliverFrame(std::shared_ptr<const std::string> frame, std::uint64_t) override {
    std::lock_guard lock(mutex_);
    frames_.push_back(std::move(frame));
  }
  void close() override {
    std::lock_guard lock(mutex_);
    closed_ = true;
  }
  std::vector<std::shared_ptr<const std::string>> frames() const {
    std::lock_guard lock(mutex_);
    return frames_;
  }
  std::vector<json> messages() const {
    std::lock_guard lock(mutex_);
    return messages_;
  }
  bool closed() const {
    std::lock_guard lock(mutex_);
    return closed_;
  }
  /// The messages of one type.
  std::vector<json> ofType(const std::string& type) const {
    std::vector<json> out;
    for (const json& m : messages()) {
      if (m.value("type", "") == type) out.push_back(m);
    }
    return out;
  }

 private:
  mutable std::mutex mutex_;
  std::vector<json> messages_;
  std::vector<std::shared_ptr<const std::string>> frames_;
  bool closed_ = false;
};

/// A valid .mgrid file of a level: each node's position made from its distinct id, so that
/// seam duplicates agree as the decoder demands.
inline std::string mgridBytes(int level) {
  const protocol::TetraGrid tetra(level);
  protocol::Mgrid grid;
  grid.level = level;
  grid.positions.resize(3 * tetra.gridNodeCount());
  for (std::size_t i = 0; i < tetra.gridNodeCount(); ++i) {
    const auto id = tetra.distinctId(tetra.node(i));
    for (int k = 0; k < 3; ++k) grid.positions[3 * i + std::size_t(k)] = double(id) * 0.01 + k;
  }
  const auto bytes = protocol::encodeMgrid(grid);
  return std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size());
}

}  // namespace membrane::api::test
