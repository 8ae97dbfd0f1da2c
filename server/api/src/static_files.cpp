#include "membrane/api/static_files.hpp"

#include <fstream>
#include <iterator>
#include <string_view>

namespace membrane::api {

namespace http = boost::beast::http;

namespace {

std::string_view mimeType(const std::filesystem::path& file) {
  const std::string ext = file.extension().string();
  if (ext == ".html" || ext == ".htm") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".yaml" || ext == ".yml") return "application/yaml";
  if (ext == ".svg") return "image/svg+xml";
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".ico") return "image/vnd.microsoft.icon";
  if (ext == ".txt") return "text/plain; charset=utf-8";
  return "application/octet-stream";
}

}  // namespace

Response serveStatic(const std::filesystem::path& root, const RequestTarget& target, const Request& request) {
  if (request.method() != http::verb::get && request.method() != http::verb::head) {
    Response response = errorResponse(405, "method_not_allowed", "static files are read with GET or HEAD", {},
                                      request.version(), request.keep_alive());
    response.set(http::field::allow, "GET, HEAD");
    return response;
  }
  std::filesystem::path file = root;
  for (const std::string& segment : target.segments) {
    // parseTarget refused "." and ".."; a segment with a slash or a NUL cannot name a file below root.
    if (segment.find('/') != std::string::npos || segment.find('\\') != std::string::npos) {
      return errorResponse(404, "not_found", "no file " + target.path, {}, request.version(), request.keep_alive());
    }
    file /= segment;
  }
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) file /= "index.html";
  std::ifstream in(file, std::ios::binary);
  if (!std::filesystem::is_regular_file(file, ec) || !in) {
    return errorResponse(404, "not_found", "no file " + target.path, {}, request.version(), request.keep_alive());
  }
  std::string body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Response response{http::status::ok, request.version()};
  response.set(http::field::content_type, mimeType(file));
  response.set(http::field::cache_control, "no-cache");
  response.keep_alive(request.keep_alive());
  if (request.method() == http::verb::head) {
    response.content_length(body.size());
  } else {
    response.body() = std::move(body);
    response.prepare_payload();
  }
  return response;
}

}  // namespace membrane::api
