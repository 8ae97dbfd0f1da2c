#pragma once
// Shared by server/api's tests (no sockets): handle()'s answer in memory, a session created and
// peers joined through it, the error of a response, a streamed file's text.

#include <gtest/gtest.h>

#include <optional>
#include <string>
#include <variant>

#include "coordinator_test_support.hpp"
#include "membrane/protocol/partition.hpp"

namespace membrane::api::test {

using bhttp::verb;

/// Coordinator::handle's answer when it is a response in memory, as every route's is but a
/// static file's GET (a FileResponse fails the test here).
inline Response handle(Coordinator& c, const Request& request) {
  Reply reply = c.handle(request);
  if (auto* response = std::get_if<Response>(&reply)) return std::move(*response);
  ADD_FAILURE() << request.target() << ": a file to stream, not a response in memory";
  return Response{};
}

/// The bytes of a streamed file's response.
inline std::string fileText(FileResponse& response) {
  auto& body = response.body();
  std::string text(std::size_t(body.size()), '\0');
  boost::beast::error_code ec;
  body.file().seek(0, ec);
  if (!ec) text.resize(body.file().read(text.data(), text.size(), ec));
  EXPECT_FALSE(ec) << ec.message();
  return text;
}

struct Created {
  std::string id;
  std::string owner;
};

inline Created createSession(Coordinator& c, double heartbeat = 2, int level = 6, bool observe = false) {
  const Response r = handle(c, makeRequest(verb::post, "/api/v1/sessions", sessionBody(heartbeat, level, observe)));
  EXPECT_EQ(r.result_int(), 201) << r.body();
  const json body = bodyOf(r);
  EXPECT_EQ(r[bhttp::field::location], "/api/v1/sessions/" + body["session"]["id"].get<std::string>());
  return {body["session"]["id"], body["owner_token"]};
}

struct Joined {
  protocol::PeerId id = 0;
  std::string token;
  json body;
};

inline Joined join(Coordinator& c, const Created& s, const std::string& role, int port, std::optional<int> face = std::nullopt) {
  json body = {{"role", role}, {"endpoint", "127.0.0.1:" + std::to_string(port)}};
  if (face) body["point_of_interest"] = {{"level", 6}, {"face", *face}};
  const Response r = handle(c, makeRequest(verb::post, "/api/v1/sessions/" + s.id + "/peers", body.dump(), s.owner));
  EXPECT_EQ(r.result_int(), 201) << r.body();
  const json out = bodyOf(r);
  return {out["peer"]["id"].get<protocol::PeerId>(), out["peer_token"], out};
}

inline json errorOf(const Response& r) { return bodyOf(r).at("error"); }

}  // namespace membrane::api::test
