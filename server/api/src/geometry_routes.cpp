// /api/v1/sessions/{id}/geometry: the session's .mgrid file, uploaded by its owner (checked and
// kept in the store's geometry file, up to store::kMaxGeometryBytes: the route's body limit) and
// read by anyone. Both are bulk transfers (Serving::OwnLock, served apart by server/http): the
// state's lock is held to check the caller and to record the result, never while 64 MiB are
// decoded, written or read.
#include "routes.hpp"

#include <boost/beast/http/field.hpp>

#include "api_error.hpp"
#include "auth.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "responses.hpp"

namespace membrane::api::detail {

namespace http = boost::beast::http;

Reply putGeometry(State& state, const Call& call) {
  const Request& request = call.request;
  const std::string id = call.param("id");
  int level = 0;
  {
    std::lock_guard lock(state.mutex);
    const SessionState& s = state.session(id);
    requireOwner(authorize(s, bearer(request)), "uploading geometry");
    level = s.scene.geometry.level;
  }
  const auto type = request[http::field::content_type];
  if (type != "application/octet-stream") {
    fail(415, "unsupported_media_type",
         "geometry is a .mgrid file sent as application/octet-stream, not " + (type.empty() ? std::string("no type") : std::string(type)));
  }
  const std::span<const std::byte> bytes(reinterpret_cast<const std::byte*>(request.body().data()), request.body().size());
  const protocol::MgridDecodeResult decoded = protocol::decodeMgrid(bytes);
  if (!decoded) fail(400, "invalid_field", "the body is not a valid .mgrid file: " + decoded.error, "body");
  if (decoded.grid->level != level) {
    fail(400, "invalid_field",
         "the .mgrid file is of level " + std::to_string(decoded.grid->level) + ", the scene's geometry.level is " +
             std::to_string(level),
         "body");
  }
  state.store.putGeometry(id, bytes);
  bool deleted = false;
  {
    std::lock_guard lock(state.mutex);
    const auto found = state.sessions.find(id);
    deleted = found == state.sessions.end();
    if (!deleted) {
      found->second.hasGeometry = true;
      state.publish(found->second, "geometry_uploaded", {{"level", level}});
    }
  }
  if (deleted) {
    // The session was deleted during the upload, after deleteSession removed its geometry.
    state.store.deleteGeometry(id);
    fail(404, "not_found", "session " + id + " was deleted during the upload");
  }
  return emptyResponse(request, 204);
}

Reply getGeometry(State& state, const Call& call) {
  const std::string id = call.param("id");
  bool has = false;
  {
    std::lock_guard lock(state.mutex);
    const SessionState& s = state.session(id);
    requireViewer(s, bearer(call.request));
    has = s.hasGeometry;
  }
  std::optional<std::vector<std::byte>> bytes = has ? state.store.geometry(id) : std::nullopt;
  if (!bytes) fail(404, "not_found", "session " + id + " has no geometry yet");
  return bodyResponse(call.request, 200, "application/octet-stream",
                      std::string(reinterpret_cast<const char*>(bytes->data()), bytes->size()));
}

}  // namespace membrane::api::detail
