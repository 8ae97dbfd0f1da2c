// libFuzzer target: Coordinator::handle, the whole REST API without sockets, and the messages
// of the control and observer WebSockets. One coordinator lives for the whole run (its state
// grows as a real one's does), with a session and a peer made at the start so that inputs
// reach the routes behind the tokens.
//
// An input: byte 0 picks the method, byte 1 the route (with the real session and peer ids),
// byte 2 the token (none, the owner's, the peer's, a wrong one), byte 3 what the rest is for
// (a request, or a control or observer message); then the target's tail up to the first '\n'
// (appended to the route: more path, a query), and the body.
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <unistd.h>
#include <variant>
#include <vector>

#include <boost/beast/http.hpp>
#include <nlohmann/json.hpp>

#include "coordinator_test_support.hpp"  // makeRequest, as the coordinator's tests build requests
#include "membrane/api/coordinator.hpp"

namespace {

using namespace membrane::api;
namespace bhttp = boost::beast::http;

class NullSink : public EventSink {
 public:
  void deliver(std::shared_ptr<const std::string>) override {}
  void deliverFrame(std::shared_ptr<const std::string>, std::uint64_t) override {}
  void close() override {}
};

struct World {
  std::filesystem::path dir;
  std::unique_ptr<Coordinator> coordinator;
  std::string session, owner, peerToken, peerId;
  std::shared_ptr<NullSink> control = std::make_shared<NullSink>(), observer = std::make_shared<NullSink>();

  World() {
    // tmpfs where there is one: a million requests write the store often.
    const std::filesystem::path base = std::filesystem::exists("/dev/shm") ? std::filesystem::path("/dev/shm") : std::filesystem::temp_directory_path();
    dir = base / ("membrane-fuzz-coordinator-" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    coordinator = std::make_unique<Coordinator>(CoordinatorOptions{dir, std::nullopt});
    const nlohmann::json scene = {{"name", "fuzz"}, {"geometry", {{"source", "sphere"}, {"level", 4}}}, {"observe", true},
                                  {"levels", {{"physics", 4}, {"network", 4}, {"render", 4}}}, {"peers", {{"renderer", "viewer"}}}};
    const Response created = call(bhttp::verb::post, "/api/v1/sessions", nlohmann::json{{"scene", scene}}.dump(), "");
    const nlohmann::json body = nlohmann::json::parse(created.body());
    session = body["session"]["id"];
    owner = body["owner_token"];
    const Response joined = call(bhttp::verb::post, "/api/v1/sessions/" + session + "/peers",
                                 nlohmann::json{{"role", "viewer"}, {"endpoint", "127.0.0.1:40000"}}.dump(), owner);
    const nlohmann::json peer = nlohmann::json::parse(joined.body());
    peerToken = peer["peer_token"];
    peerId = std::to_string(peer["peer"]["id"].get<unsigned>());
    coordinator->attach({WebSocketRoute::Kind::Control, session, std::uint32_t(std::stoul(peerId))}, control);
    coordinator->attach({WebSocketRoute::Kind::Frames, session}, observer);
  }
  ~World() {
    coordinator.reset();
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }

  Response call(bhttp::verb method, const std::string& target, const std::string& body, const std::string& token) {
    Reply reply = coordinator->handle(test::makeRequest(method, target, body, token));
    if (auto* response = std::get_if<Response>(&reply)) return std::move(*response);
    return Response{};
  }
};

// A new coordinator every 20,000 inputs: one lives long enough to reach deep states, and the
// sessions, peers and events the inputs create (up to Limits::sessions of them, as in a real one)
// do not grow the run's memory past libFuzzer's limit.
World& world() {
  static std::unique_ptr<World> w;
  static std::size_t inputs = 0;
  if (!w || ++inputs % 20000 == 0) {
    w.reset();
    w = std::make_unique<World>();
  }
  return *w;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 4) return 0;
  World& w = world();
  const std::string_view rest(reinterpret_cast<const char*>(data) + 4, size - 4);
  const std::size_t newline = rest.find('\n');
  const std::string tail(rest.substr(0, newline));
  const std::string body(newline == std::string_view::npos ? std::string_view{} : rest.substr(newline + 1));

  switch (data[3] % 4) {
    case 0: {
      (void)w.coordinator->onControlMessage(w.control, rest);
      return 0;
    }
    case 1: {
      (void)w.coordinator->onObserverMessage(w.observer, rest);
      return 0;
    }
    default: break;
  }
  static const bhttp::verb methods[] = {bhttp::verb::get, bhttp::verb::post, bhttp::verb::put, bhttp::verb::patch, bhttp::verb::delete_, bhttp::verb::head, bhttp::verb::options};
  const std::string s = "/api/v1/sessions/" + w.session;
  const std::string routes[] = {"/api/v1/sessions", s, s + "/peers", s + "/peers/" + w.peerId, s + "/peers/" + w.peerId + "/heartbeat",
                                s + "/partition", s + "/pokes", s + "/events", s + "/geometry", s + "/picks", "/healthz", "/metrics",
                                "/api/v1/openapi.json", "/", ""};
  const std::string tokens[] = {"", w.owner, w.peerToken, "not-a-token"};
  const bhttp::verb method = methods[data[0] % std::size(methods)];
  const std::string target = routes[data[1] % std::size(routes)] + tail;
  // Deleting the session or the peer would leave every later input at a 404: keep them.
  if (method == bhttp::verb::delete_ && (target == s || target == s + "/peers/" + w.peerId)) return 0;
  // handle() never throws (if it does, that is a finding), and answers every request with a
  // status the API describes: a 500 ("the coordinator failed: ...") is a fault inside.
  const Response response = w.call(method, target, body, tokens[data[2] % std::size(tokens)]);
  if (response.result_int() >= 500) {
    std::fprintf(stderr, "%s %s: %u %s\n", std::string(bhttp::to_string(method)).c_str(), target.c_str(), response.result_int(), response.body().c_str());
    std::abort();
  }
  return 0;
}
