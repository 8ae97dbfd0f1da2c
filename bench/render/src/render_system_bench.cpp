#include "membrane/bench/render_system_bench.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>

#include <boost/asio/connect.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include "membrane/control/coordinator_client.hpp"
#include "membrane/protocol/frame.hpp"
#include "membrane/protocol/scene.hpp"

extern char** environ;

namespace membrane::bench {

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

/// A child process with its stdout on a pipe; SIGINT (then SIGKILL) when it goes.
class Child {
 public:
  Child(const std::filesystem::path& program, std::vector<std::string> args, const std::filesystem::path& errLog) {
    int pipeFds[2];
    if (pipe(pipeFds) != 0) throw std::runtime_error("pipe failed");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, pipeFds[1], STDOUT_FILENO);
    posix_spawn_file_actions_addclose(&actions, pipeFds[0]);
    posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, errLog.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    std::vector<char*> argv;
    args.insert(args.begin(), program.string());
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int rc = posix_spawn(&pid_, program.c_str(), &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    close(pipeFds[1]);
    if (rc != 0) {
      close(pipeFds[0]);
      throw std::runtime_error("cannot start " + program.string() + ": " + std::strerror(rc));
    }
    out_ = fdopen(pipeFds[0], "r");
  }
  ~Child() {
    if (pid_ > 0) {
      kill(pid_, SIGINT);
      for (int i = 0; i < 100 && waitpid(pid_, nullptr, WNOHANG) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (waitpid(pid_, nullptr, WNOHANG) == 0) {
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
      }
    }
    if (out_) fclose(out_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// The next line of its stdout (blocking), empty at its end.
  std::string line() {
    char buffer[4096];
    return fgets(buffer, sizeof buffer, out_) ? std::string(buffer) : std::string();
  }

 private:
  pid_t pid_ = -1;
  FILE* out_ = nullptr;
};

std::filesystem::path beside(const char* relative) {
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return self.parent_path() / relative;
}

/// One observer: its own view, frames counted (and their metadata kept) as they arrive.
// io.run() on a thread of its own. join() after the work is closed; leaving the scope early
// (a throw: no frames came) stops io and joins, where a joinable std::thread would terminate.
class IoThread {
 public:
  explicit IoThread(asio::io_context& io) : io_(io), thread_([&io] { io.run(); }) {}
  IoThread(const IoThread&) = delete;
  IoThread& operator=(const IoThread&) = delete;
  ~IoThread() {
    if (!thread_.joinable()) return;
    io_.stop();
    thread_.join();
  }
  void join() { thread_.join(); }

 private:
  asio::io_context& io_;
  std::thread thread_;
};

class Observer : public std::enable_shared_from_this<Observer> {
 public:
  Observer(asio::io_context& io, protocol::View view) : ws_(io), view_(view) {}
  void start(const std::string& host, std::uint16_t port, const std::string& target) {
    tcp::resolver resolver(ws_.get_executor());
    beast::get_lowest_layer(ws_).connect(resolver.resolve(host, std::to_string(port)));
    ws_.read_message_max(8u << 20);
    ws_.handshake(host + ":" + std::to_string(port), target);
    ws_.text(true);
    ws_.write(asio::buffer(json{{"type", "view"}, {"view", protocol::toJson(view_)}}.dump()));
    read();
  }
  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;
      if (self->ws_.got_binary()) {
        const auto data = self->buffer_.data();
        const auto decoded = protocol::decodeFrame(std::span(static_cast<const std::byte*>(data.data()), data.size()));
        if (decoded.meta) {
          std::lock_guard lock(self->mutex_);
          self->frames_.push_back({Clock::now(), *decoded.meta, decoded.jpeg.size()});
        }
      }
      self->buffer_.consume(self->buffer_.size());
      self->read();
    });
  }
  void close() {
    beast::error_code ec;
    beast::get_lowest_layer(ws_).socket().shutdown(tcp::socket::shutdown_both, ec);
    beast::get_lowest_layer(ws_).socket().close(ec);
  }
  struct Received {
    Clock::time_point at;
    protocol::FrameMeta meta;
    std::size_t jpegBytes;
  };
  std::vector<Received> frames() {
    std::lock_guard lock(mutex_);
    return frames_;
  }

 private:
  websocket::stream<beast::tcp_stream> ws_;
  protocol::View view_;
  beast::flat_buffer buffer_;
  std::mutex mutex_;
  std::vector<Received> frames_;
};

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(q * double(v.size())))];
}

std::map<std::string, double> scrapeMetrics(const std::string& host, std::uint16_t port) {
  asio::io_context io;
  beast::tcp_stream stream(io);
  tcp::resolver resolver(io);
  stream.connect(resolver.resolve(host, std::to_string(port)));
  beast::http::request<beast::http::empty_body> request{beast::http::verb::get, "/metrics", 11};
  request.set(beast::http::field::host, host);
  beast::http::write(stream, request);
  beast::flat_buffer buffer;
  beast::http::response<beast::http::string_body> response;
  beast::http::read(stream, buffer, response);
  // Lines "membrane_frame... VALUE" of the text format (no std::regex: GCC 12's warns under -O2 sanitizers).
  std::map<std::string, double> out;
  std::istringstream lines(response.body());
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("membrane_frame", 0) != 0) continue;
    const auto space = line.find(' ');
    if (space == std::string::npos) continue;
    try {
      out[line.substr(0, space)] = std::stod(line.substr(space + 1));
    } catch (const std::exception&) {
      // not a sample line
    }
  }
  return out;
}

}  // namespace

void runRenderSystemBench(const RenderSystemBenchOptions& options, std::ostream& jsonLines, std::ostream* progress) {
  const auto coordinatorBinary = options.coordinator.empty() ? beside("../../server/cli/membrane-coordinator") : options.coordinator;
  const auto peerBinary = options.peer.empty() ? beside("../../peer/cli/membrane-peer") : options.peer;
  for (const auto& p : {coordinatorBinary, peerBinary}) {
    if (!std::filesystem::exists(p)) throw std::runtime_error("render: " + p.string() + " does not exist (--coordinator-binary, --peer-binary)");
  }
  const protocol::Scene scene = protocol::loadScene(options.scene);
  if (!scene.observe) throw std::runtime_error("render: " + options.scene.string() + " is not observed (\"observe\": true)");
  const auto scratch = std::filesystem::temp_directory_path() / ("membrane-render-bench-" + std::to_string(getpid()));
  std::filesystem::remove_all(scratch);
  std::filesystem::create_directories(scratch);

  Child coordinator(coordinatorBinary, {"--listen", "127.0.0.1:0", "--data", (scratch / "data").string()}, scratch / "coordinator.log");
  const std::string listening = coordinator.line();
  const std::string prefix = "listening on 127.0.0.1:";
  const auto at = listening.find(prefix);
  if (at == std::string::npos) throw std::runtime_error("render: the coordinator did not start: " + listening);
  const auto port = std::uint16_t(std::stoi(listening.substr(at + prefix.size())));
  const std::string url = "http://127.0.0.1:" + std::to_string(port);
  Child host(peerBinary, {"host", options.scene.string(), "--coordinator", url}, scratch / "host.log");
  const json joined = json::parse(host.line(), nullptr, false);
  if (!joined.is_object() || !joined.contains("session")) throw std::runtime_error("render: the host peer did not start (see " + (scratch / "host.log").string() + ")");
  const std::string session = joined["session"], owner = joined["owner_token"];
  Child viewer(peerBinary, {"join", "--coordinator", url, "--session", session, "--token", owner, "--role", "viewer"}, scratch / "viewer.log");
  if (viewer.line().find("joined") == std::string::npos) throw std::runtime_error("render: the viewer did not join");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // its frame connection opens
  const std::string target = "/api/v1/sessions/" + session + "/frames";
  const unsigned cores = std::thread::hardware_concurrency();

  const auto watch = [&](int count, double seconds) {
    asio::io_context io;
    std::vector<std::shared_ptr<Observer>> observers;
    for (int k = 0; k < count; ++k) {
      protocol::View view;
      view.width = options.width;
      view.height = options.height;
      view.camera.azimuth = 6.283185307179586 * k / count;  // distinct cameras: none shares a rendering
      observers.push_back(std::make_shared<Observer>(io, view));
      observers.back()->start("127.0.0.1", port, target);
    }
    IoThread runner(io);
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    asio::post(io, [&] {
      for (auto& o : observers) o->close();
    });
    runner.join();
    // IMPORTANT: the observers' sockets belong to `io`: only what they received leaves.
    std::vector<std::vector<Observer::Received>> received;
    for (auto& o : observers) received.push_back(o->frames());
    observers.clear();
    return received;
  };

  for (const int count : options.observers) {
    const auto before = scrapeMetrics("127.0.0.1", port);
    const auto observers = watch(count, 1 + options.seconds);
    const auto after = scrapeMetrics("127.0.0.1", port);
    std::vector<double> fps, renderMs, bytes;
    int level = 0;
    for (const auto& frames : observers) {
      if (frames.empty()) {
        fps.push_back(0);
        continue;
      }
      const auto from = frames.front().at + std::chrono::seconds(1);  // after a second of warm-up
      std::size_t n = 0;
      for (const auto& f : frames) {
        if (f.at < from) continue;
        ++n;
        renderMs.push_back(f.meta.renderMs);
        bytes.push_back(double(f.jpegBytes));
        level = f.meta.levelDrawn;
      }
      fps.push_back(double(n) / options.seconds);
    }
    double total = 0;
    for (double f : fps) total += f;
    const json line{{"bench", "render"},
                    {"case", "observers"},
                    {"observers", count},
                    {"width", options.width},
                    {"height", options.height},
                    {"seconds", options.seconds},
                    {"fps_each", {{"min", *std::min_element(fps.begin(), fps.end())}, {"median", median(fps)}, {"max", *std::max_element(fps.begin(), fps.end())}}},
                    {"fps_total", total},
                    {"level_drawn", level},
                    {"render_ms", median(renderMs)},
                    {"bytes_per_frame", median(bytes)},
                    {"frames_relayed", after.count("membrane_frames_relayed_total") ? after.at("membrane_frames_relayed_total") - before.at("membrane_frames_relayed_total") : 0.0},
                    {"frames_dropped", after.count("membrane_frames_dropped_total") ? after.at("membrane_frames_dropped_total") - before.at("membrane_frames_dropped_total") : 0.0},
                    {"scene", scene.name},
                    {"cores", cores}};
    jsonLines << line.dump() << '\n' << std::flush;
    if (progress) *progress << "render: " << count << " observers: " << median(fps) << " fps each (median), " << total << " in all\n";
  }

  // Poke to pixels: one observer; each poke's latency to the first frame that counts it.
  if (options.pokes > 0) {
    asio::io_context io;
    protocol::View view;
    view.width = options.width;
    view.height = options.height;
    auto observer = std::make_shared<Observer>(io, view);
    observer->start("127.0.0.1", port, target);
    IoThread runner(io);
    control::CoordinatorClient client(url);
    const auto waitFrames = [&](std::size_t count, double seconds) {
      const auto until = Clock::now() + std::chrono::duration<double>(seconds);
      while (observer->frames().size() < count && Clock::now() < until) std::this_thread::sleep_for(std::chrono::milliseconds(2));
      return observer->frames().size() >= count;
    };
    if (!waitFrames(5, 10)) throw std::runtime_error("render: no frames reached the observer");
    std::vector<double> latencies, apiMs;
    const protocol::TetraGrid grid(scene.levels.physics);
    for (int i = 0; i < options.pokes; ++i) {
      const auto frames = observer->frames();
      const std::uint64_t known = frames.back().meta.pokes;
      protocol::Poke poke{scene.levels.physics, protocol::FaceId((std::uint64_t(i) * 2654435761u) % grid.triangleCount()),
                          {1.0 / 3, 1.0 / 3, 1.0 / 3}, -0.5, 0.1, 0.0, 0.2};
      const auto sent = Clock::now();
      client.postPoke(session, owner, poke);
      apiMs.push_back(std::chrono::duration<double, std::milli>(Clock::now() - sent).count());
      std::optional<double> latency;
      const auto until = sent + std::chrono::seconds(3);
      while (!latency && Clock::now() < until) {
        for (const auto& f : observer->frames()) {
          if (f.at >= sent && f.meta.pokes > known) {
            latency = std::chrono::duration<double, std::milli>(f.at - sent).count();
            break;
          }
        }
        if (!latency) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
      if (latency) latencies.push_back(*latency);
      std::this_thread::sleep_for(std::chrono::milliseconds(150));
    }
    asio::post(io, [&] { observer->close(); });
    runner.join();
    const json line{{"bench", "render"},
                    {"case", "poke_to_pixels"},
                    {"pokes", options.pokes},
                    {"seen", latencies.size()},
                    {"width", options.width},
                    {"height", options.height},
                    {"poke_to_pixels_ms", {{"p50", quantile(latencies, 0.5)}, {"p95", quantile(latencies, 0.95)},
                                           {"max", latencies.empty() ? 0.0 : *std::max_element(latencies.begin(), latencies.end())}}},
                    {"api_ms", {{"p50", quantile(apiMs, 0.5)}, {"p95", quantile(apiMs, 0.95)}}},
                    {"targets", {{"p95_le_ms", 100}, {"met", latencies.size() == std::size_t(options.pokes) && quantile(latencies, 0.95) <= 100}}},
                    {"scene", scene.name},
                    {"cores", cores}};
    jsonLines << line.dump() << '\n' << std::flush;
    if (progress) *progress << "render: poke to pixels p50 " << quantile(latencies, 0.5) << " ms, p95 " << quantile(latencies, 0.95) << " ms\n";
  }
  std::filesystem::remove_all(scratch);
}

}  // namespace membrane::bench

