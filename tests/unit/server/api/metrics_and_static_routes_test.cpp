// /healthz, /metrics, the OpenAPI document as checked in, and the web UI's files (streamed from
// disk, never a file outside the web UI's directory).
#include <gtest/gtest.h>

#include <fstream>

#include "api_test_support.hpp"

namespace membrane::api::test {
namespace {

TEST(Coordinator, HealthMetricsOpenApiAndStaticFiles) {
  ScratchDir dir;
  ScratchDir web;
  std::ofstream(web.path() / "index.html") << "<html>membrane</html>";
  std::filesystem::create_directories(web.path() / "js");
  std::ofstream(web.path() / "js" / "app.js") << "console.log(1)";
  std::ofstream(dir.path() / "secret.txt") << "no";
  Coordinator c({dir.path() / "data", web.path()});
  createSession(c);
  const json health = bodyOf(handle(c, makeRequest(verb::get, "/healthz")));
  EXPECT_EQ(health["status"], "ok");
  EXPECT_EQ(health["sessions"], 1);
  const Response metrics = handle(c, makeRequest(verb::get, "/metrics"));
  EXPECT_NE(metrics[bhttp::field::content_type].find("text/plain"), std::string::npos);
  EXPECT_NE(metrics.body().find("membrane_sessions 1\n"), std::string::npos) << metrics.body();
  EXPECT_NE(metrics.body().find("membrane_http_requests_total{route=\"/api/v1/sessions\",method=\"POST\",status=\"201\"} 1"),
            std::string::npos)
      << metrics.body();
  const Response openapi = handle(c, makeRequest(verb::get, "/api/v1/openapi.yaml"));
  EXPECT_EQ(openapi.result_int(), 200);
  std::ifstream file(kSourceDir / "server/api/openapi.yaml");
  const std::string onDisk((std::istreambuf_iterator<char>(file)), std::istreambuf_iterator<char>());
  EXPECT_EQ(openapi.body(), onDisk) << "the served document is the checked one";

  // Files are streamed: handle() opens them (outside the state's lock) and server/http sends them.
  Reply index = c.handle(makeRequest(verb::get, "/"));
  ASSERT_TRUE(std::holds_alternative<FileResponse>(index));
  EXPECT_EQ(fileText(std::get<FileResponse>(index)), "<html>membrane</html>");
  Reply jsReply = c.handle(makeRequest(verb::get, "/js/app.js"));
  ASSERT_TRUE(std::holds_alternative<FileResponse>(jsReply));
  FileResponse& js = std::get<FileResponse>(jsReply);
  EXPECT_EQ(js.result_int(), 200);
  EXPECT_NE(js[bhttp::field::content_type].find("javascript"), std::string::npos);
  EXPECT_EQ(fileText(js), "console.log(1)");
  const Response head = handle(c, makeRequest(verb::head, "/js/app.js"));
  EXPECT_EQ(head.result_int(), 200);
  EXPECT_EQ(head[bhttp::field::content_length], "14") << "HEAD: the file's size, no body";
  EXPECT_TRUE(head.body().empty());
  for (const char* escape : {"/../secret.txt", "/js/../../secret.txt", "/%2e%2e/secret.txt", "/js/%2F..%2Fsecret.txt", "/missing.html"}) {
    const Response r = handle(c, makeRequest(verb::get, escape));
    EXPECT_TRUE(r.result_int() == 400 || r.result_int() == 404) << escape << " " << r.result_int();
    EXPECT_EQ(r.body().find("no\n"), std::string::npos);
  }
  EXPECT_EQ(handle(c, makeRequest(verb::post, "/index.html", "x")).result_int(), 405);
}

}  // namespace
}  // namespace membrane::api::test
