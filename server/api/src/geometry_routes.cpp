// /api/v1/sessions/{id}/geometry: the session's .mgrid file, uploaded by its owner (checked and
// kept in the store, up to store::kMaxGeometryBytes: the route's body limit) and read by anyone.
#include "routes.hpp"

#include <boost/beast/http/field.hpp>

#include "api_error.hpp"
#include "auth.hpp"
#include "membrane/protocol/mgrid.hpp"
#include "responses.hpp"

namespace membrane::api::detail {

namespace http = boost::beast::http;

Reply putGeometry(State& state, const Call& call) {
  SessionState& s = state.session(call.param("id"));
  const Request& request = call.request;
  requireOwner(authorize(s, bearer(request)), "uploading geometry");
  const auto type = request[http::field::content_type];
  if (type != "application/octet-stream") {
    fail(415, "unsupported_media_type",
         "geometry is a .mgrid file sent as application/octet-stream, not " + (type.empty() ? std::string("no type") : std::string(type)));
  }
  const auto* bytes = reinterpret_cast<const std::byte*>(request.body().data());
  const protocol::MgridDecodeResult decoded = protocol::decodeMgrid({bytes, request.body().size()});
  if (!decoded) fail(400, "invalid_field", "the body is not a valid .mgrid file: " + decoded.error, "body");
  if (decoded.grid->level != s.scene.geometry.level) {
    fail(400, "invalid_field",
         "the .mgrid file is of level " + std::to_string(decoded.grid->level) + ", the scene's geometry.level is " +
             std::to_string(s.scene.geometry.level),
         "body");
  }
  state.store.transaction([&] {
    state.store.putGeometry(s.record.id, {bytes, request.body().size()});
    s.hasGeometry = true;
    state.publish(s, "geometry_uploaded", {{"level", decoded.grid->level}});
  });
  return emptyResponse(request, 204);
}

Reply getGeometry(State& state, const Call& call) {
  const SessionState& s = state.session(call.param("id"));
  std::optional<std::vector<std::byte>> bytes = s.hasGeometry ? state.store.geometry(s.record.id) : std::nullopt;
  if (!bytes) fail(404, "not_found", "session " + s.record.id + " has no geometry yet");
  return bodyResponse(call.request, 200, "application/octet-stream",
                      std::string(reinterpret_cast<const char*>(bytes->data()), bytes->size()));
}

}  // namespace membrane::api::detail
