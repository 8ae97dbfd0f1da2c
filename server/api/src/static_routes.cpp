// What is served as it is stored: the OpenAPI document (compiled in from server/api/openapi.yaml)
// and the web UI's files (--webui DIR, for every target outside /api that no route has).
// IMPORTANT: both run without the state's lock (Serving::Unlocked, and staticFile is not in
// the table): they read nothing but state.options, and a file is opened here and streamed by
// server/http with Beast's file_body, so a large or slow file holds up no other client.
#include "routes.hpp"

#include <filesystem>

#include <boost/beast/http/field.hpp>

#include "api_error.hpp"
#include "responses.hpp"

extern const char* const kMembraneOpenApiYaml;  // generated from server/api/openapi.yaml

namespace membrane::api::detail {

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

Reply openApiDocument(State&, const Call& call) {
  return bodyResponse(call.request, 200, "application/yaml", kMembraneOpenApiYaml);
}

/// GET and HEAD of a file under the web UI's directory ("/" is index.html): 404 for a file that
/// is not there or a target that would leave the directory (STYLE.md: empty, relative or ".."
/// targets are refused before this, by parseTarget), 405 for other methods.
Reply staticFile(State& state, const Call& call) {
  const Request& request = call.request;
  const RequestTarget& target = call.target;
  if (!state.options.webuiDir) fail(404, "not_found", "no route " + target.path);
  if (request.method() != http::verb::get && request.method() != http::verb::head) {
    Response response = errorResponse(405, "method_not_allowed", "static files are read with GET or HEAD", {},
                                      request.version(), request.keep_alive());
    response.set(http::field::allow, "GET, HEAD");
    return response;
  }
  std::filesystem::path file = *state.options.webuiDir;
  for (const std::string& segment : target.segments) {
    // parseTarget refused "." and ".."; a segment with a slash (an escaped one) cannot name a file below the root.
    if (segment.find('/') != std::string::npos || segment.find('\\') != std::string::npos) {
      fail(404, "not_found", "no file " + target.path);
    }
    file /= segment;
  }
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec)) file /= "index.html";
  http::file_body::value_type body;
  boost::beast::error_code openEc;
  if (std::filesystem::is_regular_file(file, ec)) body.open(file.c_str(), boost::beast::file_mode::scan, openEc);
  if (!body.is_open()) fail(404, "not_found", "no file " + target.path);
  const std::uint64_t size = body.size();
  if (request.method() == http::verb::head) {
    Response response{http::status::ok, request.version()};
    response.set(http::field::content_type, mimeType(file));
    response.set(http::field::cache_control, "no-cache");
    response.keep_alive(request.keep_alive());
    response.content_length(size);
    return response;
  }
  FileResponse response{std::piecewise_construct, std::make_tuple(std::move(body)),
                        std::make_tuple(http::status::ok, request.version())};
  response.set(http::field::content_type, mimeType(file));
  response.set(http::field::cache_control, "no-cache");
  response.keep_alive(request.keep_alive());
  response.content_length(size);
  return response;
}

}  // namespace membrane::api::detail
