#include "membrane/remesh/contained.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <new>
#include <stdexcept>

namespace membrane::remesh {

namespace {

// What the child writes: one byte saying which, then the payload's length (8 bytes, native
// order: the same program reads it), then the payload.
enum class Kind : std::uint8_t { Result = 1, Error = 2 };

bool writeAll(int fd, const void* data, std::size_t size) {
  const char* p = static_cast<const char*>(data);
  while (size > 0) {
    const ssize_t n = ::write(fd, p, size);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    p += n;
    size -= std::size_t(n);
  }
  return true;
}

[[noreturn]] void childMain(int fd, const std::function<std::vector<char>()>& work, const ChildLimits& limits) {
  if (limits.memoryBytes > 0) {
    const rlimit cap{rlim_t(limits.memoryBytes), rlim_t(limits.memoryBytes)};
    ::setrlimit(RLIMIT_AS, &cap);
  }
  Kind kind = Kind::Result;
  std::vector<char> payload;
  try {
    payload = work();
  } catch (const std::bad_alloc&) {
    kind = Kind::Error;
    const std::string what = "needs more than the reader's " + std::to_string(limits.memoryBytes >> 20) + " MiB of memory";
    payload.assign(what.begin(), what.end());
  } catch (const std::exception& e) {
    kind = Kind::Error;
    const std::string what = e.what();
    payload.assign(what.begin(), what.end());
  } catch (...) {
    kind = Kind::Error;
    const std::string what = "the reader threw something that is not an exception";
    payload.assign(what.begin(), what.end());
  }
  const std::uint64_t size = payload.size();
  const bool ok = writeAll(fd, &kind, 1) && writeAll(fd, &size, sizeof size) && writeAll(fd, payload.data(), payload.size());
  ::_exit(ok ? 0 : 3);  // no atexit handlers, no destructors of the parent's objects
}

std::string signalName(int sig) {
  const char* name = ::strsignal(sig);
  return "signal " + std::to_string(sig) + (name != nullptr ? std::string(", ") + name : std::string());
}

}  // namespace

std::variant<std::vector<char>, std::string, ChildFailure> runContained(const std::function<std::vector<char>()>& work, const ChildLimits& limits) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) throw std::runtime_error(std::string("cannot make a pipe for the reader: ") + std::strerror(errno));
  // The child gets a copy of every stdio buffer: one flushed there (assimp's assertion
  // message flushes stdout through std::cerr's tie) would print the parent's output twice.
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int error = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::runtime_error(std::string("cannot start the reader's process: ") + std::strerror(error));
  }
  if (pid == 0) {
    ::close(fds[0]);
    childMain(fds[1], work, limits);
  }
  ::close(fds[1]);

  // Read everything the child writes (it blocks once the pipe is full), until it closes its
  // end or the deadline passes.
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(limits.seconds));
  std::vector<char> bytes;
  bool timedOut = false;
  char buffer[1 << 16];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) {
      timedOut = true;
      break;
    }
    pollfd p{fds[0], POLLIN, 0};
    const int ready = ::poll(&p, 1, int(std::min<long long>(left, 1000)));
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) continue;
    const ssize_t n = ::read(fds[0], buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    bytes.insert(bytes.end(), buffer, buffer + n);
  }
  ::close(fds[0]);
  if (timedOut) ::kill(pid, SIGKILL);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (timedOut) {
    return ChildFailure{"the reader ran past its limit of " + std::to_string(int(limits.seconds)) + " s and was stopped"};
  }
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    if (sig == SIGKILL && limits.memoryBytes > 0) return ChildFailure{"the reader was killed (" + signalName(sig) + "), perhaps for memory"};
    return ChildFailure{"the reader crashed (" + signalName(sig) + ")"};
  }
  const std::size_t header = 1 + sizeof(std::uint64_t);
  if (bytes.size() < header) {
    if (WIFEXITED(status) && WEXITSTATUS(status) != 0) return ChildFailure{"the reader failed (exit status " + std::to_string(WEXITSTATUS(status)) + ")"};
    return ChildFailure{"the reader ended without an answer"};
  }
  Kind kind;
  std::uint64_t size = 0;
  std::memcpy(&kind, bytes.data(), 1);
  std::memcpy(&size, bytes.data() + 1, sizeof size);
  if (size != bytes.size() - header || (kind != Kind::Result && kind != Kind::Error)) return ChildFailure{"the reader's answer is cut short"};
  std::vector<char> payload(bytes.begin() + std::ptrdiff_t(header), bytes.end());
  if (kind == Kind::Error) return std::string(payload.begin(), payload.end());
  return payload;
}

}  // namespace membrane::remesh
