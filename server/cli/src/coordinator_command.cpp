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

namespace membrane::coordinator_cli {

namespace {

int serve(const std::string& listen, const std::filesystem::path& data, const std::optional<std::filesystem::path>& webui,
          int threads, std::ostream& out, std::ostream& err) {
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
    api::Coordinator coordinator({data, webui});
    http::ServerOptions options;
    options.address = address->address;
    options.port = address->port;
    options.threads = threads;
    http::Server server(coordinator, options);
    const auto endpoint = server.endpoint();
    const std::string shown = endpoint.address().is_v6() ? "[" + endpoint.address().to_string() + "]"
                                                         : endpoint.address().to_string();
    out << "listening on " << shown << ":" << endpoint.port() << std::endl;
    server.run();
    coordinator.flush();
    out << "stopped; state flushed to " << (data / "coordinator.sqlite").string() << std::endl;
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

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error, out, err) == 0 ? 0 : 2;
  }
  if (data.empty()) {
    err << "membrane-coordinator: --data DIR is required to serve (where the sessions are kept)\n";
    return 2;
  }
  return serve(listen, data, webui.empty() ? std::nullopt : std::optional<std::filesystem::path>(webui), threads, out, err);
}

}  // namespace membrane::coordinator_cli
