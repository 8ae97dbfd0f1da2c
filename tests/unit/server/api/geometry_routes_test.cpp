// /api/v1/sessions/{id}/geometry: a .mgrid upload is checked (type, token, bytes, level) and reads
// back byte for byte; transfers, which run without the state's lock, race deletes and the other
// routes without a wrong answer or a row left behind.
#include <gtest/gtest.h>

#include <atomic>
#include <thread>
#include <vector>

#include "api_test_support.hpp"
#include "membrane/store/store.hpp"

namespace membrane::api::test {
namespace {

TEST(Coordinator, GeometryRoundTripsAndIsChecked) {
  ScratchDir dir;
  Coordinator c({dir.path(), std::nullopt});
  const Created s = createSession(c, 2, 3);
  const std::string route = "/api/v1/sessions/" + s.id + "/geometry";
  EXPECT_EQ(handle(c, makeRequest(verb::get, route)).result_int(), 404);

  const std::string body = mgridBytes(3);
  EXPECT_EQ(handle(c, makeRequest(verb::put, route, body, s.owner, "application/json")).result_int(), 415);
  EXPECT_EQ(handle(c, makeRequest(verb::put, route, body, {}, "application/octet-stream")).result_int(), 401);
  std::string corrupt = body;
  corrupt[100] ^= 1;
  Response r = handle(c, makeRequest(verb::put, route, corrupt, s.owner, "application/octet-stream"));
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_EQ(errorOf(r)["field"], "body");
  EXPECT_EQ(handle(c, makeRequest(verb::put, route, body, s.owner, "application/octet-stream")).result_int(), 204);
  r = handle(c, makeRequest(verb::get, route));
  EXPECT_EQ(r.result_int(), 200);
  EXPECT_EQ(r.body(), body);
  EXPECT_TRUE(bodyOf(handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)))["has_geometry"]);

  // A file of another level than the scene's geometry.level.
  const Created other = createSession(c, 2, 4);
  r = handle(c, makeRequest(verb::put, "/api/v1/sessions/" + other.id + "/geometry", body, other.owner, "application/octet-stream"));
  EXPECT_EQ(r.result_int(), 400);
  EXPECT_NE(errorOf(r)["message"].get<std::string>().find("level 3"), std::string::npos) << r.body();
}

// Uploads and downloads of a session's geometry on two threads, the other routes on a third,
// and the session deleted half-way: every answer is one the API allows (a download is the
// uploaded file or a 404, never a part of it), and the deleted session's geometry is gone
// from the store's file (looked at before load(), which would drop it anyway). ThreadSanitizer
// runs this test (.ci/test): the transfers take the state's lock themselves.
TEST(Coordinator, GeometryTransfersRaceADeleteAndTheOtherRoutes) {
  ScratchDir dir;
  const std::string body = mgridBytes(6);
  std::string id;
  {
    Coordinator c({dir.path(), std::nullopt});
    const Created s = createSession(c, 2, 6);
    id = s.id;
    const std::string route = "/api/v1/sessions/" + s.id + "/geometry";
    std::atomic<bool> deleted{false}, done{false};
    std::atomic<int> puts{0}, gets{0}, others{0};
    std::vector<std::string> wrong;  // each thread's findings, appended under this lock
    std::mutex wrongMutex;
    const auto note = [&](const std::string& what) {
      std::lock_guard lock(wrongMutex);
      wrong.push_back(what);
    };
    std::thread uploader([&] {
      for (int i = 0; i < 60 || !deleted; ++i) {
        const bool before = deleted;
        const unsigned status =
            handle(c, makeRequest(verb::put, route, body, s.owner, "application/octet-stream")).result_int();
        if (status == 204 && before == false) ++puts;
        if (status != 204 && status != 404) note("PUT " + std::to_string(status));
        if (before && status != 404) note("PUT after the delete: " + std::to_string(status));
      }
    });
    std::thread downloader([&] {
      for (int i = 0; i < 60; ++i) {
        const bool before = deleted;
        const Response r = handle(c, makeRequest(verb::get, route));
        if (r.result_int() == 200) {
          ++gets;
          if (r.body() != body) note("GET gave " + std::to_string(r.body().size()) + " bytes");
        } else if (r.result_int() != 404) {
          note("GET " + std::to_string(r.result_int()));
        }
        if (before && r.result_int() != 404) note("GET after the delete: " + std::to_string(r.result_int()));
      }
    });
    std::thread other([&] {
      // Until the transfers end; the delete once 20 uploads went in.
      while (!done) {
        if (handle(c, makeRequest(verb::get, "/healthz")).result_int() != 200) note("healthz");
        const unsigned status = handle(c, makeRequest(verb::get, "/api/v1/sessions/" + s.id)).result_int();
        if (status != 200 && status != 404) note("GET session " + std::to_string(status));
        ++others;
        if (!deleted && puts >= 20) {
          EXPECT_EQ(handle(c, makeRequest(verb::delete_, "/api/v1/sessions/" + s.id, "", s.owner)).result_int(), 204);
          deleted = true;
        }
      }
    });
    uploader.join();
    downloader.join();
    done = true;
    other.join();
    EXPECT_EQ(wrong, std::vector<std::string>{});
    EXPECT_TRUE(deleted);
    EXPECT_GT(others, 0);
    EXPECT_EQ(handle(c, makeRequest(verb::get, route)).result_int(), 404);
  }
  membrane::store::Store store(dir.path());
  EXPECT_FALSE(store.hasGeometry(id));
  EXPECT_TRUE(store.load().sessions.empty());
}

}  // namespace
}  // namespace membrane::api::test
