// The parameter REST routes over real sockets: request bodies (type, size, JSON), every route
// answering from a ParameterApi that follows the contract, and every refusal in the envelope.

#include <gtest/gtest.h>

#include <cstdio>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "net/http_client.h"
#include "net/server_fixture.h"
#include "net/test_parameter_api.h"

namespace rovdepth::net::testing {
namespace {

using nlohmann::json;

constexpr const char* kPilotToken = "pilot-token-0123456789abcdef";
constexpr const char* kObserverToken = "observer-token-0123456789abcdef";

class RestTest : public ServerTest {
 protected:
  void SetUp() override {
    ServerTest::SetUp();
    options_.access.pilot_token = kPilotToken;
    options_.access.observer_token = kObserverToken;
    parameters_ = &api_;
  }
  static std::string Pilot() {
    return std::string("Authorization: Bearer ") + kPilotToken + "\r\n";
  }
  static std::string Observer() {
    return std::string("Authorization: Bearer ") + kObserverToken + "\r\n";
  }
  std::optional<HttpResponse> Patch(const std::string& body,
                                    const std::string& type = "application/merge-patch+json") {
    return RequestWithBody(port(), "PATCH", "/api/v1/params",
                           Pilot() + "Content-Type: " + type + "\r\n", body);
  }
  TestParameterApi api_;
};

json Body(const HttpResponse& response) { return json::parse(response.body, nullptr, false); }

void ExpectError(const std::optional<HttpResponse>& response, int status, const std::string& code) {
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, status) << response->body;
  EXPECT_EQ(response->Header("content-type"), "application/json");
  const json body = Body(*response);
  ASSERT_TRUE(body.is_object()) << response->body;
  EXPECT_EQ(body["error"]["status"], status) << response->body;
  EXPECT_EQ(body["error"]["code"], code) << response->body;
  EXPECT_TRUE(body["error"]["message"].is_string());
}

std::string MergePatchType() { return "Content-Type: application/merge-patch+json\r\n"; }
std::string JsonType() { return "Content-Type: application/json\r\n"; }

TEST_F(RestTest, GetParamsIsTheApisDocument) {
  StartServer();
  const auto response = Request(port(), "GET", "/api/v1/params", Pilot());
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 200);
  EXPECT_EQ(response->Header("content-type"), "application/json");
  EXPECT_EQ(response->Header("cache-control"), "no-store");
  EXPECT_EQ(Body(*response), api_.params());
  const auto schema = Request(port(), "GET", "/api/v1/params/schema", Pilot());
  ASSERT_TRUE(schema);
  EXPECT_EQ(schema->status, 200);
  EXPECT_EQ(Body(*schema)["properties"]["matcher"]["properties"]["type"]["x-effect"], "rebuild");
}

TEST_F(RestTest, PatchAppliesAndAnswersWithTheNewDocument) {
  StartServer();
  const auto response = Patch(R"({"overlay": {"alpha": 0.75, "max_distance_mm": 3000}})");
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 200) << response->body;
  const json body = Body(*response);
  EXPECT_EQ(body["params"]["overlay"]["alpha"], 0.75);
  EXPECT_EQ(body["applies_from_frame"], 101);
  EXPECT_EQ(body["changed"], json({"/overlay/alpha", "/overlay/max_distance_mm"}));
  EXPECT_EQ(api_.params()["overlay"]["max_distance_mm"], 3000);
  EXPECT_EQ(api_.last_role(), Role::kPilot);
  const auto history = Request(port(), "GET", "/api/v1/params/history", Pilot());
  ASSERT_TRUE(history);
  const json changes = Body(*history)["changes"];
  ASSERT_EQ(changes.size(), 1u);
  EXPECT_EQ(changes[0]["role"], "pilot");
  EXPECT_EQ(changes[0]["changes"][0]["old"], 0.5);
  EXPECT_EQ(changes[0]["changes"][0]["new"], 0.75);
}

TEST_F(RestTest, CharsetUtf8IsAcceptedAndTypesCompareWithoutCase) {
  StartServer();
  for (const char* type :
       {"application/merge-patch+json; charset=utf-8", "Application/Merge-Patch+JSON",
        "application/merge-patch+json;charset=\"UTF-8\""}) {
    SCOPED_TRACE(type);
    const auto response = Patch(R"({"overlay": {"alpha": 0.3}})", type);
    ASSERT_TRUE(response);
    EXPECT_EQ(response->status, 200) << response->body;
  }
}

TEST_F(RestTest, ChunkedBodiesAreRead) {
  StartServer();
  const auto response =
      RequestChunked(port(), "PATCH", "/api/v1/params", Pilot() + MergePatchType(),
                     {"{\"overlay\": ", "{\"alpha\"", ": 0.25}}"});
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 200) << response->body;
  EXPECT_EQ(api_.params()["overlay"]["alpha"], 0.25);
}

TEST_F(RestTest, KeepAliveGoesOnAfterABodyThatWasRead) {
  StartServer();
  HttpConnection connection(port());
  for (double alpha : {0.1, 0.2, 0.3}) {
    const std::string body = json{{"overlay", {{"alpha", alpha}}}}.dump();
    ASSERT_TRUE(connection.Send(
        "PATCH /api/v1/params HTTP/1.1\r\nHost: x\r\n" + Pilot() + MergePatchType() +
        "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body));
    const auto response = connection.ReadResponse();
    ASSERT_TRUE(response) << alpha;
    EXPECT_EQ(response->status, 200);
    EXPECT_NE(response->Header("connection"), "close");
    EXPECT_EQ(api_.params()["overlay"]["alpha"], alpha);
  }
}

TEST_F(RestTest, RejectedPatchNamesEveryPathAndChangesNothing) {
  StartServer();
  const json before = api_.params();
  const auto response =
      Patch(R"({"overlay": {"alpha": 7, "colour": "red"}, "rig": {"width": 1280}})");
  ExpectError(response, 422, "invalid_parameters");
  const json problems = Body(*response)["error"]["problems"];
  ASSERT_EQ(problems.size(), 3u) << response->body;
  std::set<std::string> paths;
  for (const json& problem : problems) paths.insert(problem["path"].get<std::string>());
  EXPECT_EQ(paths, (std::set<std::string>{"/overlay/alpha", "/overlay/colour", "/rig/width"}));
  EXPECT_EQ(api_.params(), before);
  ExpectError(Patch(R"({"overlay": {"min_distance_mm": 5000}})"), 422, "invalid_parameters");
  EXPECT_EQ(api_.params(), before);
}

TEST_F(RestTest, MalformedJsonIs400WithThePosition) {
  StartServer();
  const auto response = Patch(R"({"overlay": {"alpha": 0.5,}})");
  ExpectError(response, 400, "bad_json");
  const json error = Body(*response)["error"];
  EXPECT_EQ(error["at_byte"], 26) << response->body;  // the '}' after the comma
  EXPECT_NE(error["message"].get<std::string>().find("byte 26"), std::string::npos);

  ExpectError(Patch("{\"overlay\": {\"alpha\": \"\xff\xfe\"}}"), 400, "bad_json");  // not UTF-8
  ExpectError(Patch(R"({"overlay": {"alpha": 0.1, "alpha": 0.2}})"), 400, "bad_json");
  ExpectError(Patch(""), 400, "bad_json");
  ExpectError(SendRaw(port(), "PATCH /api/v1/params HTTP/1.1\r\nHost: x\r\n" + Pilot() +
                                  MergePatchType() + "Content-Length: 00\r\n\r\n"),
              400, "bad_json");
  ExpectError(Patch(std::string(100, '[') + std::string(100, ']')), 400, "bad_json");
  EXPECT_EQ(api_.writes(), 0);  // none of them reached the parameter API
}

TEST_F(RestTest, WrongContentTypeIs415) {
  StartServer();
  ExpectError(Patch(R"({"overlay": {"alpha": 0.5}})", "application/json"), 415,
              "unsupported_media_type");
  ExpectError(Patch(R"({"overlay": {"alpha": 0.5}})", "text/plain"), 415, "unsupported_media_type");
  ExpectError(
      Patch(R"({"overlay": {"alpha": 0.5}})", "application/merge-patch+json; charset=latin1"), 415,
      "unsupported_media_type");
  ExpectError(RequestWithBody(port(), "PATCH", "/api/v1/params", Pilot(), "{}"), 415,
              "unsupported_media_type");
  ExpectError(RequestWithBody(port(), "PUT", "/api/v1/presets/clear-water",
                              Pilot() + MergePatchType(), "{}"),
              415, "unsupported_media_type");
  ExpectError(RequestWithBody(port(), "POST", "/api/v1/session", "Content-Type: text/plain\r\n",
                              R"({"token": "x"})"),
              415, "unsupported_media_type");
  EXPECT_EQ(api_.writes(), 0);
}

TEST_F(RestTest, BodyOver64KiBIs413ByContentLengthBeforeReading) {
  StartServer();
  // Only the head is sent: the answer comes from Content-Length alone.
  HttpConnection connection(port());
  ASSERT_TRUE(connection.Send("PATCH /api/v1/params HTTP/1.1\r\nHost: x\r\n" + Pilot() +
                              MergePatchType() + "Content-Length: 65537\r\n\r\n"));
  const auto response = connection.ReadResponse();
  ExpectError(response, 413, "body_too_large");
  EXPECT_TRUE(connection.ClosedByServer());
  // Exactly the limit is read (and then judged as JSON).
  const std::string padded = "{\"overlay\": {\"alpha\": 0.5}}" + std::string(65536 - 27, ' ');
  ASSERT_EQ(padded.size(), 65536u);
  const auto at_limit = Patch(padded);
  ASSERT_TRUE(at_limit);
  EXPECT_EQ(at_limit->status, 200) << at_limit->body;
  EXPECT_EQ(api_.writes(), 1);
}

TEST_F(RestTest, ChunkedBodyOver64KiBIs413WhileReading) {
  StartServer();
  HttpConnection connection(port());
  ASSERT_TRUE(connection.Send("PATCH /api/v1/params HTTP/1.1\r\nHost: x\r\n" + Pilot() +
                              MergePatchType() + "Transfer-Encoding: chunked\r\n\r\n"));
  // 60 KiB arrive, then a chunk that would pass the limit: refused before its data is sent.
  const std::string chunk(60 * 1024, ' ');
  char size[32];
  std::snprintf(size, sizeof size, "%zx\r\n", chunk.size());
  ASSERT_TRUE(connection.Send(size + chunk + "\r\n"));
  ASSERT_TRUE(connection.Send("1400\r\n"));  // 5120 bytes more
  const auto response = connection.ReadResponse();
  ExpectError(response, 413, "body_too_large");
  EXPECT_TRUE(connection.ClosedByServer());
  EXPECT_EQ(api_.writes(), 0);

  ExpectError(
      RequestChunked(port(), "PATCH", "/api/v1/params", Pilot() + MergePatchType(), {"{}", "zz"}),
      400, "bad_json");
}

TEST_F(RestTest, BrokenChunkedFramingIs400) {
  StartServer();
  const auto response =
      SendRaw(port(), "PATCH /api/v1/params HTTP/1.1\r\nHost: x\r\n" + Pilot() + MergePatchType() +
                          "Transfer-Encoding: chunked\r\n\r\nxyz\r\n{}\r\n0\r\n\r\n");
  ExpectError(response, 400, "bad_chunked_body");
  ExpectError(
      SendRaw(port(), "PATCH /api/v1/params HTTP/1.1\r\nHost: x\r\n" + Pilot() + MergePatchType() +
                          "Transfer-Encoding: gzip\r\nContent-Length: 2\r\n\r\n{}"),
      400, "bad_transfer_encoding");
}

TEST_F(RestTest, PresetsRoundTrip) {
  StartServer();
  const std::string patch = R"({"overlay": {"max_distance_mm": 800}})";
  const auto created =
      RequestWithBody(port(), "PUT", "/api/v1/presets/turbid", Pilot() + JsonType(), patch);
  ASSERT_TRUE(created);
  EXPECT_EQ(created->status, 201) << created->body;
  EXPECT_EQ(created->Header("location"), "/api/v1/presets/turbid");
  const auto replaced =
      RequestWithBody(port(), "PUT", "/api/v1/presets/turbid",
                      Pilot() + "Content-Type: application/json; charset=utf-8\r\n", patch);
  ASSERT_TRUE(replaced);
  EXPECT_EQ(replaced->status, 200);
  ExpectError(RequestWithBody(port(), "PUT", "/api/v1/presets/bad", Pilot() + JsonType(),
                              R"({"overlay": {"alpha": -1}})"),
              422, "invalid_parameters");

  const auto one = Request(port(), "GET", "/api/v1/presets/turbid", Pilot());
  ASSERT_TRUE(one);
  EXPECT_EQ(one->status, 200);
  EXPECT_EQ(Body(*one)["patch"], json::parse(patch));
  const auto list = Request(port(), "GET", "/api/v1/presets", Pilot());
  ASSERT_TRUE(list);
  EXPECT_EQ(Body(*list)["presets"].size(), 1u);

  const auto applied = Request(port(), "POST", "/api/v1/presets/turbid/apply", Pilot());
  ASSERT_TRUE(applied);
  EXPECT_EQ(applied->status, 200) << applied->body;
  EXPECT_EQ(api_.params()["overlay"]["max_distance_mm"], 800);

  const auto deleted = Request(port(), "DELETE", "/api/v1/presets/turbid", Pilot());
  ASSERT_TRUE(deleted);
  EXPECT_EQ(deleted->status, 204);
  EXPECT_TRUE(deleted->body.empty());
  ExpectError(Request(port(), "GET", "/api/v1/presets/turbid", Pilot()), 404, "not_found");
  ExpectError(Request(port(), "DELETE", "/api/v1/presets/turbid", Pilot()), 404, "not_found");
  ExpectError(Request(port(), "POST", "/api/v1/presets/turbid/apply", Pilot()), 404, "not_found");
}

TEST_F(RestTest, BadPresetNamesAre404BeforeTheApi) {
  StartServer();
  const int calls = api_.calls();
  for (const std::string& name : {std::string(65, 'a'), std::string("a%20b"), std::string("a%2Fb"),
                                  std::string("caf\xc3\xa9"), std::string("x:y")}) {
    SCOPED_TRACE(name);
    ExpectError(Request(port(), "GET", "/api/v1/presets/" + name, Pilot()), 404, "not_found");
    ExpectError(Request(port(), "POST", "/api/v1/presets/" + name + "/apply", Pilot()), 404,
                "not_found");
  }
  EXPECT_EQ(api_.calls(), calls);
  const auto longest = Request(port(), "GET", "/api/v1/presets/" + std::string(64, 'a'), Pilot());
  ASSERT_TRUE(longest);
  EXPECT_EQ(Body(*longest)["error"]["message"], "no preset \"" + std::string(64, 'a') + "\"");
  EXPECT_EQ(api_.calls(), calls + 1);  // a valid name reaches the API, which has no such preset
}

TEST_F(RestTest, WrongMethodsAre405WithAllow) {
  StartServer();
  const struct {
    const char* method;
    const char* path;
    const char* allow;
  } cases[] = {
      {"POST", "/api/v1/params", "GET, HEAD, PATCH"},
      {"PUT", "/api/v1/params", "GET, HEAD, PATCH"},
      {"PATCH", "/api/v1/params/schema", "GET, HEAD"},
      {"DELETE", "/api/v1/params/history", "GET, HEAD"},
      {"POST", "/api/v1/presets", "GET, HEAD"},
      {"POST", "/api/v1/presets/turbid", "GET, HEAD, PUT, DELETE"},
      {"GET", "/api/v1/presets/turbid/apply", "POST"},
      {"PUT", "/api/v1/session", "GET, HEAD, POST, DELETE"},
      {"POST", "/api/v1/layouts", "GET, HEAD"},
      {"POST", "/api/v1/layouts/van", "GET, HEAD, PUT, DELETE"},
      {"PUT", "/api/v1/openapi.json", "GET, HEAD"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(std::string(c.method) + " " + c.path);
    const auto response = Request(port(), c.method, c.path, Pilot());
    ExpectError(response, 405, "method_not_allowed");
    EXPECT_EQ(response->Header("allow"), c.allow);
  }
  EXPECT_EQ(api_.calls(), 0);
}

TEST_F(RestTest, HeadGivesTheHeadersOfGet) {
  StartServer();
  const auto get = Request(port(), "GET", "/api/v1/params", Pilot());
  const auto head = Request(port(), "HEAD", "/api/v1/params", Pilot());
  ASSERT_TRUE(get && head);
  EXPECT_EQ(head->status, 200);
  EXPECT_EQ(head->Header("content-length"), std::to_string(get->body.size()));
  EXPECT_TRUE(head->body.empty());
}

TEST_F(RestTest, TokenInTheUrlIsRefused) {
  StartServer();
  for (const char* path :
       {"/api/v1/params?token=pilot-token-0123456789abcdef", "/api/v1/status?x=1&TOKEN=abc",
        "/index.html?access_token=1", "/stream/overlay.mjpg?session=abc"}) {
    SCOPED_TRACE(path);
    ExpectError(Request(port(), "GET", path), 400, "token_in_url");
  }
  const auto fine = Request(port(), "GET", "/api/v1/status?tokens=1&x=token");
  ASSERT_TRUE(fine);
  EXPECT_EQ(fine->status, 200);
}

TEST_F(RestTest, OpenApiDocumentIsServedFromShared) {
  const std::string document = R"({"openapi": "3.1.0", "info": {"title": "t", "version": "1"}})";
  WriteFile(shared_ / "openapi.json", document);
  StartServer();
  const auto response = Get(port(), "/api/v1/openapi.json");  // no credentials needed
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 200);
  EXPECT_EQ(response->Header("content-type"), "application/json");
  EXPECT_EQ(response->body, document);
}

class NoParameterApiTest : public RestTest {
 protected:
  void SetUp() override {
    RestTest::SetUp();
    parameters_ = nullptr;
  }
};

TEST_F(NoParameterApiTest, ParameterRoutesAre404) {
  StartServer();
  ExpectError(Request(port(), "GET", "/api/v1/params", Pilot()), 404, "not_found");
  ExpectError(Request(port(), "GET", "/api/v1/presets/a", Pilot()), 404, "not_found");
  const auto patch = Patch("{}");
  ExpectError(patch, 404, "not_found");
  EXPECT_EQ(Body(*patch)["error"]["message"], "no parameter API on this server");
  // The rest of the server is unchanged.
  const auto status = Get(port(), "/api/v1/status");
  ASSERT_TRUE(status);
  EXPECT_EQ(status->status, 200);
}

}  // namespace
}  // namespace rovdepth::net::testing
