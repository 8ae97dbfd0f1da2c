#pragma once
// A request target split into its path segments and query parameters (percent-decoded).
// Rejects what no route can mean: a target that is not absolute, or has empty, "." or ".."
// segments, NUL bytes or bad escapes.

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace membrane::api {

struct RequestTarget {
  std::string path;                       // decoded, "/a/b"
  std::vector<std::string> segments;      // {"a", "b"}; {} for "/"
  std::map<std::string, std::string> query;
};

/// std::nullopt for a malformed target.
std::optional<RequestTarget> parseTarget(std::string_view target);

}  // namespace membrane::api
