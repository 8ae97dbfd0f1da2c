#include "membrane/coordinator_cli/coordinator_command.hpp"

#include <exception>
#include <filesystem>
#include <optional>
#include <ostream>
#include <string>

#include <CLI/CLI.hpp>

#include "membrane/api/coordinator.hpp"
#include "membrane/http/server.hpp"
#include "membrane/protocol/endpoint.hpp"
#include "membrane/protocol/tetra_grid.hpp"

namespace membrane::coordinator_cli {

namespace {

int serve(const std::string& listen, const std::filesystem::path& data, const std::optional<std::filesystem::path>& webui,
          int threads, const api::Limits& limits, std::size_t eventQueue, std::ostream& out, std::ostream& err) {
  const std::optional<protocol::Endpoint> address = protocol::parseEndpoint(listen);
  if (!address) {
    err << "membrane-coordinator: --listen: expected HOST:PORT (e.g. 127.0.0.1:8080 or [::1]:8080), got \"" << listen << "\"\n";
    return 2;
  }
  if (webui && !std::filesystem::is_directory(*webui)) {
    err << "membrane-coordinator: --webui: " << *webui << " is not a directory\n";
    return 2;
  }
  try {
    api::Coordinator coordinator({data, webui, limits});
    http::ServerOptions options;
    options.address = address->address;
    options.port = address->port;
    options.threads = threads;
    options.webSocketQueueLimit = eventQueue;
    http::Server server(coordinator, options);
    const auto endpoint = server.endpoint();
    const std::string shown = endpoint.address().is_v6() ? "[" + endpoint.address().to_string() + "]"
                                                         : endpoint.address().to_string();
    out << "listening on " << shown << ":" << endpoint.port() << std::endl;
    server.run();
    coordinator.flush();
    out << "stopped; state flushed to " << (data / "coordinator.sqlite").string() << " and "
        << (data / "geometry.sqlite").string() << std::endl;
    return 0;
  } catch (const std::exception& error) {
    err << "membrane-coordinator: " << error.what() << "\n";
    return 1;
  }
}

}  // namespace

int runCoordinatorCommand(int argc, char** argv, std::ostream& out, std::ostream& err) {
  CLI::App app{"membrane-coordinator: sessions, peers, partitions and events of membrane over REST and WebSocket"};
  app.name("membrane-coordinator");
  std::string listen = "127.0.0.1:8080";
  std::string data;
  std::string webui;
  int threads = 1;
  app.add_option("--listen", listen, "HOST:PORT to listen on (port 0: any free port, printed at start)")
      ->capture_default_str();
  app.add_option("--data", data, "directory of the SQLite state (created if missing)");
  app.add_option("--webui", webui, "directory of the web UI's static files, served outside /api")->check(CLI::ExistingDirectory);
  app.add_option("--threads", threads,
                 "I/O threads (requests are served under one lock: more threads only help with many slow clients)")->check(CLI::Range(1, 64))->capture_default_str();
  // Limits: each reached with an error naming its flag, each counted in /metrics
  // (membrane_limit_refusals_total{limit}).
  api::Limits limits;
  std::size_t eventQueue = http::ServerOptions{}.webSocketQueueLimit;
  std::int64_t idleSeconds = limits.sessionIdle.count();
  app.add_option("--max-body", limits.bodyBytes, "bytes of a JSON request body (413 beyond)")
      ->check(CLI::Range(std::uint64_t{1024}, std::uint64_t{1} << 30))->capture_default_str()->group("Limits");
  app.add_option("--max-geometry", limits.geometryBytes, "bytes of a geometry (.mgrid) upload (413 beyond; at most the default)")
      ->check(CLI::Range(std::uint64_t{1024}, api::kMaxGeometryUploadBytes))->capture_default_str()->group("Limits");
  app.add_option("--max-level", limits.level, "highest level of a scene's geometry, physics, network and render (400 beyond)")
      ->check(CLI::Range(protocol::kMinLevel, protocol::kMaxLevel))->capture_default_str()->group("Limits");
  app.add_option("--max-sessions", limits.sessions, "sessions held (409 limit_reached beyond)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{1000000}))->capture_default_str()->group("Limits");
  app.add_option("--max-peers", limits.peersPerSession, "peers of one session (409 limit_reached beyond)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{1024}))->capture_default_str()->group("Limits");
  app.add_option("--max-observers", limits.observersPerSession,
                 "event and frame streams of one session (409 limit_reached at the upgrade beyond)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{100000}))->capture_default_str()->group("Limits");
  app.add_option("--event-queue", eventQueue,
                 "messages queued for one slow WebSocket client; beyond, the oldest go and it is told how many")
      ->check(CLI::Range(std::size_t{1}, std::size_t{1000000}))->capture_default_str()->group("Limits");
  app.add_option("--session-idle", idleSeconds,
                 "seconds after which a session without peers and without events is deleted (0: never)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{10} * 365 * 24 * 3600))->capture_default_str()->group("Limits");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error, out, err) == 0 ? 0 : 2;
  }
  if (data.empty()) {
    err << "membrane-coordinator: --data DIR is required to serve (where the sessions are kept)\n";
    return 2;
  }
  limits.sessionIdle = std::chrono::seconds(idleSeconds);
  return serve(listen, data, webui.empty() ? std::nullopt : std::optional<std::filesystem::path>(webui), threads, limits,
               eventQueue, out, err);
}

}  // namespace membrane::coordinator_cli
