#pragma once
// The web UI's static files (webui/), served for every GET outside the API.

#include <filesystem>

#include "membrane/api/coordinator.hpp"
#include "membrane/api/request_target.hpp"

namespace membrane::api {

/// GET and HEAD of a file under root ("/" is index.html): 404 for a file that is not there or a
/// target that would leave root (STYLE.md: empty, relative or ".." targets are refused before
/// this, by parseTarget), 405 for other methods.
Response serveStatic(const std::filesystem::path& root, const RequestTarget& target, const Request& request);

}  // namespace membrane::api
