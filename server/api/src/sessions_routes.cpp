// /api/v1/sessions and /api/v1/sessions/{id}: create, list, read and delete sessions.
#include "routes.hpp"

#include <boost/beast/http/field.hpp>

#include "api_error.hpp"
#include "auth.hpp"
#include "membrane/api/tokens.hpp"
#include "membrane/protocol/json_fields.hpp"
#include "request_fields.hpp"
#include "responses.hpp"
#include "views.hpp"

namespace membrane::api::detail {

namespace http = boost::beast::http;
namespace jf = protocol::json_fields;

Reply createSession(State& state, const Call& call) {
  const json body = parseBody(call.request, false);
  protocol::Scene scene;
  double timeout = kDefaultHeartbeatTimeoutSeconds;
  bool isPrivate = false;
  try {
    jf::ObjectReader object(body, "body");
    const json& sceneJson = object.required("scene");
    if (const json* t = object.optional("heartbeat_timeout_s")) {
      timeout = jf::readNumber(*t, object.pathOf("heartbeat_timeout_s"));
      if (!(timeout >= 0.1 && timeout <= 3600)) {
        jf::fieldError(object.pathOf("heartbeat_timeout_s"), "must be from 0.1 to 3600 s, got " + jf::describe(*t));
      }
    }
    if (const json* p = object.optional("private")) {
      if (!p->is_boolean()) jf::fieldError(object.pathOf("private"), "must be true or false, got " + jf::describe(*p));
      isPrivate = p->get<bool>();
    }
    object.finish();
    scene = protocol::parseScene(sceneJson);  // its paths start at "scene", the body's field
  } catch (const jf::FieldError& fault) {
    failField(fault, "body");
  }
  const Limits& limits = state.options.limits;
  const std::pair<const char*, int> levels[] = {{"scene.geometry.level", scene.geometry.level},
                                                {"scene.levels.physics", scene.levels.physics},
                                                {"scene.levels.network", scene.levels.network},
                                                {"scene.levels.render", scene.levels.render}};
  for (const auto& [field, level] : levels) {
    if (level > limits.level) {
      state.atLimit(Limit::Level, 400, "invalid_field",
                    std::string(field) + ": " + std::to_string(level) + " is above this coordinator's limit of " +
                        std::to_string(limits.level) + " (--max-level)",
                    field);
    }
  }
  if (state.sessions.size() >= limits.sessions) {
    state.atLimit(Limit::Sessions, 409, "limit_reached",
                  "the coordinator holds " + std::to_string(limits.sessions) + " sessions, its limit (--max-sessions)");
  }
  SessionState s;
  s.scene = scene;
  s.sceneJson = protocol::toJson(scene);
  const std::string ownerToken = randomHex32();
  do {
    s.record.id = randomHex8();
  } while (state.sessions.count(s.record.id) != 0);
  s.record.name = scene.name;
  s.record.sceneJson = jsonText(s.sceneJson);
  s.record.ownerTokenHash = tokenHash(ownerToken);
  const std::string viewerToken = isPrivate ? randomHex32() : std::string();
  if (isPrivate) s.record.viewerTokenHash = tokenHash(viewerToken);
  s.record.sessionKey = randomHex32();
  s.record.heartbeatTimeoutSeconds = timeout;
  s.record.createdAtMs = s.lastActiveMs = nowMs();
  s.record.nextPeerId = 1;
  s.record.partitionVersion = 0;
  auto& stored = state.sessions.emplace(s.record.id, std::move(s)).first->second;
  try {
    state.store.transaction([&] {
      state.store.putSession(stored.record);
      state.publish(stored, "session_created", {{"session", summaryJson(stored)}});
      state.replan(stored);
    });
  } catch (...) {
    state.sessions.erase(stored.record.id);
    throw;
  }
  json created = {{"session", sessionJson(stored)}, {"owner_token", ownerToken}};
  if (isPrivate) created["viewer_token"] = viewerToken;
  Response response = jsonResponse(call.request, 201, created);
  response.set(http::field::location, "/api/v1/sessions/" + stored.record.id);
  return response;
}

Reply listSessions(State& state, const Call& call) {
  json list = json::array();
  for (const auto& [id, s] : state.sessions) list.push_back(listedJson(s));
  return jsonResponse(call.request, 200, {{"sessions", list}});
}

Reply getSession(State& state, const Call& call) {
  const SessionState& s = state.session(call.param("id"));
  requireViewer(s, bearer(call.request));
  if (!s.body) s.body = std::make_shared<const std::string>(sessionJson(s).dump(-1, ' ', false, json::error_handler_t::replace));
  return bodyResponse(call.request, 200, "application/json", *s.body);
}

// Serving::OwnLock: the geometry goes after the lock is let go (its file has a lock of its own,
// which a transfer of another session may hold for a while).
Reply deleteSession(State& state, const Call& call) {
  std::string id;
  std::vector<std::shared_ptr<EventSink>> closing;
  {
    std::lock_guard lock(state.mutex);
    SessionState& s = state.session(call.param("id"));
    requireOwner(authorize(s, bearer(call.request)), "deleting a session");
    id = s.record.id;
    closing = state.removeSession(s, "session_deleted");
  }
  for (const auto& sink : closing) sink->close();
  state.deleteGeometryOfRemoved(id);  // the session is gone all the same
  return emptyResponse(call.request, 204);
}

}  // namespace membrane::api::detail
