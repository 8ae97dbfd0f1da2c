#include "membrane/coordinator_cli/coordinator_command.hpp"

#include <exception>
#include <filesystem>
#include <ostream>
#include <string>

#include <CLI/CLI.hpp>

#include "membrane/api/coordinator.hpp"
#include "membrane/http/server.hpp"
#ifdef MEMBRANE_WITH_BENCH
#include "membrane/bench/partition_bench.hpp"
#endif

namespace membrane::coordinator_cli {

namespace {

struct ListenAddress {
  std::string host;
  std::uint16_t port = 0;
};

/// "127.0.0.1:8080" or "[::1]:8080"; the address itself is checked when the server binds it.
std::optional<ListenAddress> parseListen(const std::string& text) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon + 1 >= text.size()) return std::nullopt;
  std::string host = text.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  const std::string port = text.substr(colon + 1);
  if (host.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
  const unsigned long value = std::stoul(port);
  if (value > 65535) return std::nullopt;
  return ListenAddress{host, std::uint16_t(value)};
}

int serve(const std::string& listen, const std::filesystem::path& data, const std::optional<std::filesystem::path>& webui,
          int threads, std::ostream& out, std::ostream& err) {
  const auto address = parseListen(listen);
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
    options.address = address->host;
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
  app.require_subcommand(0, 1);

#ifdef MEMBRANE_WITH_BENCH
  CLI::App* bench = app.add_subcommand("bench", "benchmarks, as JSON lines");
  bench->require_subcommand(1);
  CLI::App* partition = bench->add_subcommand("partition", "the partition planner against METIS on the same tile graph");
  bench::PartitionBenchOptions benchOptions;
  bool json = false;
  partition->add_flag("--json", json, "JSON lines on stdout (the default; the flag is accepted for scripts)");
  partition->add_flag("--quick", benchOptions.quick, "levels 6 and 7 only, fewer repeats (for tests)");
  partition->add_option("--levels", benchOptions.levels, "grid levels")->delimiter(',')->check(CLI::Range(4, 11));
  partition->add_option("--actors", benchOptions.actors, "actor counts")->delimiter(',')->check(CLI::Range(1, 64));
#endif

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& error) {
    return app.exit(error, out, err) == 0 ? 0 : 2;
  }
#ifdef MEMBRANE_WITH_BENCH
  if (partition->parsed()) return bench::runPartitionBench(benchOptions, out, err);
#endif
  if (data.empty()) {
    err << "membrane-coordinator: --data DIR is required to serve (where the sessions are kept)\n";
    return 2;
  }
  return serve(listen, data, webui.empty() ? std::nullopt : std::optional<std::filesystem::path>(webui), threads, out, err);
}

}  // namespace membrane::coordinator_cli
