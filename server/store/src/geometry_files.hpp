// The geometry of each session as a file, DIR/geometry/<session id>.mgrid, outside SQLite: a
// 50 MB blob written through SQLite held its one write lock (and the coordinator's state) for
// half a second, and reading it back took as long again. Files are written whole to a temporary
// name, synced and renamed over the old one, so a reader sees the old bytes or the new ones and
// a crash leaves one of the two.
#pragma once

#include <cstddef>
#include <filesystem>
#include <mutex>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

namespace membrane::store {

class GeometryFiles {
 public:
  /// Creates the directory if missing. std::runtime_error naming it when that fails.
  explicit GeometryFiles(std::filesystem::path directory);

  /// Every call is safe from any thread, concurrently with the others: writes (and list) take
  /// turns on an internal lock; reads and remove take none. std::invalid_argument for a session id that is not a file
  /// name (anything but [0-9A-Za-z_-]); std::runtime_error naming the file for I/O errors.
  void write(const std::string& sessionId, std::span<const std::byte> bytes);
  std::optional<std::vector<std::byte>> read(const std::string& sessionId) const;
  bool exists(const std::string& sessionId) const;
  /// No-op if absent.
  void remove(const std::string& sessionId);
  /// The sessions with a file; removes what an interrupted write left behind (*.tmp).
  std::set<std::string> list();

  const std::filesystem::path& directory() const { return directory_; }

 private:
  std::filesystem::path pathOf(const std::string& sessionId) const;

  std::filesystem::path directory_;
  std::mutex writing_;
};

}  // namespace membrane::store
