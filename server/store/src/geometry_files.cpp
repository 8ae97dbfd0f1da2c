#include "geometry_files.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace membrane::store {
namespace {

constexpr std::string_view kSuffix = ".mgrid";
constexpr std::string_view kTemporarySuffix = ".mgrid.tmp";

[[noreturn]] void failIo(std::string_view what, const std::filesystem::path& path, int code) {
  throw std::runtime_error("membrane::store: " + std::string(what) + " '" + path.string() + "': " + std::strerror(code));
}

/// Closes on every path out; close errors after a successful fsync cannot lose data.
/// missingIsFine: a file that does not exist is not an error, and present() says so.
class File {
 public:
  File(const std::filesystem::path& path, int flags, std::string_view what, bool missingIsFine = false)
      : fd_(::open(path.c_str(), flags | O_CLOEXEC, 0644)) {
    if (fd_ < 0 && !(missingIsFine && errno == ENOENT)) failIo(what, path, errno);
  }
  ~File() {
    if (fd_ >= 0) ::close(fd_);
  }
  File(const File&) = delete;
  File& operator=(const File&) = delete;
  bool present() const { return fd_ >= 0; }
  int fd() const { return fd_; }

 private:
  int fd_;
};

}  // namespace

GeometryFiles::GeometryFiles(std::filesystem::path directory) : directory_(std::move(directory)) {
  std::error_code ec;
  std::filesystem::create_directories(directory_, ec);
  if (ec) throw std::runtime_error("membrane::store: cannot create '" + directory_.string() + "': " + ec.message());
}

std::filesystem::path GeometryFiles::pathOf(const std::string& sessionId) const {
  const bool name = !sessionId.empty() && sessionId.size() <= 64 &&
                    std::all_of(sessionId.begin(), sessionId.end(), [](char c) {
                      return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_' || c == '-';
                    });
  if (!name) throw std::invalid_argument("membrane::store: session id '" + sessionId + "' is not a file name");
  return directory_ / (sessionId + std::string(kSuffix));
}

void GeometryFiles::write(const std::string& sessionId, std::span<const std::byte> bytes) {
  const std::filesystem::path path = pathOf(sessionId);
  const std::filesystem::path temporary = directory_ / (sessionId + std::string(kTemporarySuffix));
  std::lock_guard lock(writing_);  // one temporary name a session: writers take turns
  try {
    {
      File file(temporary, O_WRONLY | O_CREAT | O_TRUNC, "cannot create");
      std::size_t done = 0;
      while (done < bytes.size()) {
        const ssize_t n = ::write(file.fd(), bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) failIo("cannot write", temporary, errno);
        done += static_cast<std::size_t>(n);
      }
      if (::fsync(file.fd()) != 0) failIo("cannot sync", temporary, errno);
    }
    if (::rename(temporary.c_str(), path.c_str()) != 0) failIo("cannot rename to", path, errno);
  } catch (...) {
    ::unlink(temporary.c_str());  // the old file, if any, is untouched
    throw;
  }
  // The rename itself is durable once the directory is synced.
  File dir(directory_, O_RDONLY | O_DIRECTORY, "cannot open");
  if (::fsync(dir.fd()) != 0) failIo("cannot sync", directory_, errno);
}

std::optional<std::vector<std::byte>> GeometryFiles::read(const std::string& sessionId) const {
  const std::filesystem::path path = pathOf(sessionId);
  const File file(path, O_RDONLY, "cannot open", true);
  if (!file.present()) return std::nullopt;
  struct stat info {};
  if (::fstat(file.fd(), &info) != 0) failIo("cannot stat", path, errno);
  std::vector<std::byte> bytes(static_cast<std::size_t>(info.st_size));
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::read(file.fd(), bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) failIo("cannot read", path, errno);
    if (n == 0) throw std::runtime_error("membrane::store: '" + path.string() + "' shrank while it was read");
    done += static_cast<std::size_t>(n);
  }
  return bytes;
}

bool GeometryFiles::exists(const std::string& sessionId) const {
  std::error_code ec;
  return std::filesystem::is_regular_file(pathOf(sessionId), ec);
}

void GeometryFiles::remove(const std::string& sessionId) {
  // Without the writers' lock: a delete (under the coordinator's state lock) must not wait for
  // an upload's write. An upload that renames after this recreates the file; its caller finds
  // the session gone and removes it again.
  const std::filesystem::path path = pathOf(sessionId);
  if (::unlink(path.c_str()) != 0 && errno != ENOENT) failIo("cannot remove", path, errno);
}

std::set<std::string> GeometryFiles::list() {
  std::lock_guard lock(writing_);
  std::set<std::string> sessions;
  std::error_code ec;
  std::filesystem::directory_iterator entries(directory_, ec);
  if (ec) throw std::runtime_error("membrane::store: cannot list '" + directory_.string() + "': " + ec.message());
  for (const auto& entry : entries) {
    const std::string name = entry.path().filename().string();
    std::error_code ignored;  // a leftover that cannot go now goes at the next start
    if (name.ends_with(kTemporarySuffix)) {
      std::filesystem::remove(entry.path(), ignored);
    } else if (name.ends_with(kSuffix) && entry.is_regular_file(ignored)) {
      sessions.insert(name.substr(0, name.size() - kSuffix.size()));
    }
  }
  return sessions;
}

}  // namespace membrane::store
