// Access over real sockets: the matrix of none / observer / pilot × every route, cookie sessions
// (login, use, logout, expiry), the Origin check, bearer and cookie side by side, the login
// limit, which answers allow every origin, and that no token ever reaches the log.

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "base/log.h"
#include "net/http_client.h"
#include "net/server_fixture.h"
#include "net/test_parameter_api.h"

namespace rovdepth::net::testing {
namespace {

using nlohmann::json;

constexpr const char* kPilotToken = "pilot-token-0123456789abcdef";
constexpr const char* kObserverToken = "observer-token-0123456789abcdef";

class AuthTest : public ServerTest {
 protected:
  void SetUp() override {
    ServerTest::SetUp();
    log::SetSink([this](std::string_view line) {
      std::lock_guard lock(log_mutex_);
      log_ += std::string(line) + "\n";
    });
    options_.access.pilot_token = kPilotToken;
    options_.access.observer_token = kObserverToken;
    options_.access.open_reads = false;
    parameters_ = &api_;
    WriteFile(shared_ / "openapi.json", R"({"openapi": "3.1.0"})");
  }
  void TearDown() override {
    StopServer();
    log::SetSink({});
    ServerTest::TearDown();
  }
  std::string Log() {
    std::lock_guard lock(log_mutex_);
    return log_;
  }
  std::string Origin() const {
    return "Origin: http://127.0.0.1:" + std::to_string(port()) + "\r\n";
  }
  std::string HostHeaderValue() const { return "127.0.0.1:" + std::to_string(port()); }

  // Sends a request with Host: 127.0.0.1:<port> (what a browser on the page would send).
  std::optional<HttpResponse> Send(const std::string& method, const std::string& path,
                                   const std::string& headers, const std::string& body = {},
                                   bool with_body = false) {
    std::string request = method + " " + path + " HTTP/1.1\r\nHost: " + HostHeaderValue() +
                          "\r\nConnection: close\r\n" + headers;
    if (with_body) request += "Content-Length: " + std::to_string(body.size()) + "\r\n";
    request += "\r\n" + body;
    return SendRaw(port(), request, method == "HEAD");
  }

  // Logs in with `token`; returns the cookie header line for later requests ("" on failure).
  std::string Login(const std::string& token) {
    const auto response =
        Send("POST", "/api/v1/session", "Content-Type: application/json\r\n" + Origin(),
             json{{"token", token}}.dump(), true);
    if (!response || response->status != 200) return {};
    const std::string set_cookie = response->Header("set-cookie");
    return "Cookie: " + set_cookie.substr(0, set_cookie.find(';')) + "\r\n";
  }

  TestParameterApi api_;
  std::mutex log_mutex_;
  std::string log_;
};

std::string BearerHeader(const char* token) {
  return std::string("Authorization: Bearer ") + token + "\r\n";
}

struct RouteCase {
  const char* method;
  const char* path;
  const char* content_type;  // nullptr: no body
  const char* body;
  enum Kind { kPublic, kRead, kWrite } kind;
};

const RouteCase kRouteCases[] = {
    {"GET", "/", nullptr, nullptr, RouteCase::kPublic},
    {"GET", "/shared/status.example.json", nullptr, nullptr, RouteCase::kPublic},
    {"GET", "/api/v1/openapi.json", nullptr, nullptr, RouteCase::kPublic},
    {"GET", "/api/v1/status", nullptr, nullptr, RouteCase::kRead},
    {"HEAD", "/api/v1/status", nullptr, nullptr, RouteCase::kRead},
    {"HEAD", "/api/v1/snapshot/overlay.jpg", nullptr, nullptr, RouteCase::kRead},
    {"HEAD", "/api/v1/snapshot/distance.png", nullptr, nullptr, RouteCase::kRead},
    {"HEAD", "/stream/overlay.mjpg", nullptr, nullptr, RouteCase::kRead},
    {"GET", "/api/v1/params", nullptr, nullptr, RouteCase::kRead},
    {"GET", "/api/v1/params/schema", nullptr, nullptr, RouteCase::kRead},
    {"GET", "/api/v1/params/history", nullptr, nullptr, RouteCase::kRead},
    {"GET", "/api/v1/presets", nullptr, nullptr, RouteCase::kRead},
    {"GET", "/api/v1/presets/clear-water", nullptr, nullptr, RouteCase::kRead},
    {"PATCH", "/api/v1/params", "application/merge-patch+json", R"({"overlay": {"alpha": 0.4}})",
     RouteCase::kWrite},
    {"PUT", "/api/v1/presets/clear-water", "application/json", R"({"overlay": {"alpha": 0.6}})",
     RouteCase::kWrite},
    {"POST", "/api/v1/presets/clear-water/apply", nullptr, nullptr, RouteCase::kWrite},
    {"DELETE", "/api/v1/presets/clear-water", nullptr, nullptr, RouteCase::kWrite},
};

enum class Who { kNobody, kObserver, kPilot };

// What the access check makes of `who` on `kind`: 401, 403, or 0 for "let through".
int ExpectedRefusal(Who who, RouteCase::Kind kind, bool open_reads) {
  switch (kind) {
    case RouteCase::kPublic:
      return 0;
    case RouteCase::kRead:
      return who == Who::kNobody && !open_reads ? 401 : 0;
    case RouteCase::kWrite:
      return who == Who::kNobody ? 401 : who == Who::kObserver ? 403 : 0;
  }
  return -1;
}

void RunMatrix(AuthTest& test, bool open_reads, bool by_cookie,
               const std::function<std::optional<HttpResponse>(const RouteCase&, Who)>& send) {
  for (Who who : {Who::kNobody, Who::kObserver, Who::kPilot}) {
    for (const RouteCase& c : kRouteCases) {
      SCOPED_TRACE(std::string(c.method) + " " + c.path + " as " +
                   (who == Who::kNobody     ? "nobody"
                    : who == Who::kObserver ? "observer"
                                            : "pilot") +
                   (by_cookie ? " (cookie)" : " (bearer)") + (open_reads ? ", open reads" : ""));
      const auto response = send(c, who);
      ASSERT_TRUE(response);
      const int refusal = ExpectedRefusal(who, c.kind, open_reads);
      if (refusal) {
        EXPECT_EQ(response->status, refusal) << response->body;
        if (refusal == 401) {
          EXPECT_EQ(response->Header("www-authenticate"), "Bearer realm=\"rovdepth\"");
        }
      } else {
        EXPECT_NE(response->status, 401) << response->body;
        EXPECT_NE(response->status, 403) << response->body;
        // (A snapshot before the first frame is 503 no_frame: past the access check.)
        EXPECT_TRUE(response->status < 500 || response->status == 503) << response->body;
      }
      // Every origin may read only what anybody may read; never a write, never a closed read.
      const bool everyone = c.kind == RouteCase::kRead && open_reads;
      if (!everyone) {
        EXPECT_EQ(response->Header("access-control-allow-origin"), "");
      } else if (!refusal) {
        EXPECT_EQ(response->Header("access-control-allow-origin"), "*");
      }
    }
  }
  (void)test;
}

TEST_F(AuthTest, MatrixWithBearerTokens) {
  for (bool open_reads : {false, true}) {
    options_.access.open_reads = open_reads;
    StartServer();
    RunMatrix(*this, open_reads, false, [&](const RouteCase& c, Who who) {
      std::string headers = who == Who::kPilot      ? BearerHeader(kPilotToken)
                            : who == Who::kObserver ? BearerHeader(kObserverToken)
                                                    : std::string();
      if (c.content_type) headers += std::string("Content-Type: ") + c.content_type + "\r\n";
      return Send(c.method, c.path, headers, c.body ? c.body : "", c.content_type != nullptr);
    });
    StopServer();
  }
  EXPECT_GT(api_.writes(), 0);
  EXPECT_EQ(api_.last_role(), Role::kPilot);
}

TEST_F(AuthTest, MatrixWithSessionCookies) {
  StartServer();
  const std::string pilot = Login(kPilotToken), observer = Login(kObserverToken);
  ASSERT_FALSE(pilot.empty());
  ASSERT_FALSE(observer.empty());
  RunMatrix(*this, false, true, [&](const RouteCase& c, Who who) {
    std::string headers = who == Who::kPilot ? pilot : who == Who::kObserver ? observer : "";
    headers += Origin();
    if (c.content_type) headers += std::string("Content-Type: ") + c.content_type + "\r\n";
    return Send(c.method, c.path, headers, c.body ? c.body : "", c.content_type != nullptr);
  });
}

TEST_F(AuthTest, LoginHandsOutAnHttpOnlyStrictCookieAndLogoutEndsIt) {
  StartServer();
  const auto login =
      Send("POST", "/api/v1/session", "Content-Type: application/json\r\n" + Origin(),
           json{{"token", kPilotToken}}.dump(), true);
  ASSERT_TRUE(login);
  EXPECT_EQ(login->status, 200) << login->body;
  EXPECT_EQ(json::parse(login->body), json({{"role", "pilot"}, {"expires_in_s", 12 * 3600}}));
  const std::string set_cookie = login->Header("set-cookie");
  EXPECT_EQ(set_cookie.rfind("rovdepth_session=", 0), 0u) << set_cookie;
  for (const char* attribute : {"; HttpOnly", "; SameSite=Strict", "; Path=/", "; Max-Age=43200"})
    EXPECT_NE(set_cookie.find(attribute), std::string::npos) << attribute;
  EXPECT_EQ(set_cookie.find("Secure"), std::string::npos);  // plain HTTP: it would never return
  EXPECT_EQ(set_cookie.find(kPilotToken), std::string::npos);
  EXPECT_EQ(login->Header("access-control-allow-origin"), "");
  const std::string cookie = "Cookie: " + set_cookie.substr(0, set_cookie.find(';')) + "\r\n";

  const auto read = Send("GET", "/api/v1/params", cookie);
  ASSERT_TRUE(read);
  EXPECT_EQ(read->status, 200);

  const auto logout = Send("DELETE", "/api/v1/session", cookie + Origin());
  ASSERT_TRUE(logout);
  EXPECT_EQ(logout->status, 204);
  EXPECT_NE(logout->Header("set-cookie").find("Max-Age=0"), std::string::npos);
  const auto after = Send("GET", "/api/v1/params", cookie);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->status, 401);
}

TEST_F(AuthTest, SessionsExpire) {
  options_.access.session_lifetime_s = 1;
  StartServer();
  const std::string cookie = Login(kObserverToken);
  ASSERT_FALSE(cookie.empty());
  EXPECT_EQ(Send("GET", "/api/v1/params", cookie)->status, 200);
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));
  EXPECT_EQ(Send("GET", "/api/v1/params", cookie)->status, 401);
}

TEST_F(AuthTest, LoginBodiesAreCheckedWithoutEchoingTheToken) {
  StartServer();
  const std::string type = "Content-Type: application/json\r\n";
  const auto wrong =
      Send("POST", "/api/v1/session", type, R"({"token": "not-a-token-at-all-0123"})", true);
  ASSERT_TRUE(wrong);
  EXPECT_EQ(wrong->status, 401);
  EXPECT_EQ(wrong->Header("set-cookie"), "");
  EXPECT_EQ(wrong->body.find("not-a-token"), std::string::npos);
  for (const char* body : {R"({"token": 12345678901234567890})", R"({"tok": "x"})", R"(["x"])",
                           R"({"token": "x", "role": "pilot"})"}) {
    const auto response = Send("POST", "/api/v1/session", type, body, true);
    ASSERT_TRUE(response);
    EXPECT_EQ(response->status, 422) << body;
    EXPECT_EQ(json::parse(response->body)["error"]["problems"][0]["path"], "/token");
    EXPECT_EQ(response->body.find("12345678901234567890"), std::string::npos);
  }
  const auto malformed = Send("POST", "/api/v1/session", type, R"({"token": )", true);
  ASSERT_TRUE(malformed);
  EXPECT_EQ(malformed->status, 400);
}

TEST_F(AuthTest, CookieWritesNeedTheServersOwnOrigin) {
  StartServer();
  const std::string cookie = Login(kPilotToken);
  ASSERT_FALSE(cookie.empty());
  const std::string patch = R"({"overlay": {"alpha": 0.9}})";
  const std::string type = "Content-Type: application/merge-patch+json\r\n";
  for (const std::string& origin : {std::string("Origin: http://evil.example\r\n"),
                                    std::string("Origin: http://127.0.0.1:1\r\n"),
                                    std::string("Origin: null\r\n"), std::string()}) {
    SCOPED_TRACE(origin);
    const auto response = Send("PATCH", "/api/v1/params", cookie + type + origin, patch, true);
    ASSERT_TRUE(response);
    EXPECT_EQ(response->status, 403);
    EXPECT_EQ(json::parse(response->body)["error"]["code"], "origin_refused");
  }
  EXPECT_EQ(api_.writes(), 0);
  // Reads by cookie need no Origin; a write from the page itself goes through.
  EXPECT_EQ(Send("GET", "/api/v1/params", cookie + "Origin: http://evil.example\r\n")->status, 200);
  EXPECT_EQ(Send("PATCH", "/api/v1/params", cookie + type + Origin(), patch, true)->status, 200);
  // A bearer token is no ambient credential: Origin does not matter for it.
  EXPECT_EQ(Send("PATCH", "/api/v1/params",
                 BearerHeader(kPilotToken) + type + "Origin: http://evil.example\r\n", patch, true)
                ->status,
            200);
  // Logging in from another site's page is refused too.
  const auto foreign_login =
      Send("POST", "/api/v1/session",
           "Content-Type: application/json\r\nOrigin: http://evil.example\r\n",
           json{{"token", kPilotToken}}.dump(), true);
  ASSERT_TRUE(foreign_login);
  EXPECT_EQ(foreign_login->status, 403);
}

TEST_F(AuthTest, AllowedOriginsMayUseTheCookie) {
  options_.access.allowed_origins = {"http://dashboard.local:3000"};
  StartServer();
  const std::string cookie = Login(kPilotToken);
  const auto response = Send("PATCH", "/api/v1/params",
                             cookie +
                                 "Content-Type: application/merge-patch+json\r\n"
                                 "Origin: http://dashboard.local:3000\r\n",
                             R"({"overlay": {"alpha": 0.9}})", true);
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 200);
}

TEST_F(AuthTest, BearerWinsOverTheCookie) {
  StartServer();
  const std::string pilot_cookie = Login(kPilotToken);
  // An observer's bearer token with a pilot's cookie: the token says who it is.
  const auto response = Send("PATCH", "/api/v1/params",
                             pilot_cookie + BearerHeader(kObserverToken) + Origin() +
                                 "Content-Type: application/merge-patch+json\r\n",
                             R"({"overlay": {"alpha": 0.9}})", true);
  ASSERT_TRUE(response);
  EXPECT_EQ(response->status, 403);
}

TEST_F(AuthTest, FailedLoginsGet429WithRetryAfter) {
  StartServer();
  const std::string type = "Content-Type: application/json\r\n";
  const std::string wrong = R"({"token": "wrong-token-0123456789abc"})";
  for (int i = 0; i < 5; ++i) {
    const auto response = Send("POST", "/api/v1/session", type, wrong, true);
    ASSERT_TRUE(response);
    EXPECT_EQ(response->status, 401) << i;
  }
  const auto blocked =
      Send("POST", "/api/v1/session", type, json{{"token", kPilotToken}}.dump(), true);
  ASSERT_TRUE(blocked);
  EXPECT_EQ(blocked->status, 429);
  const int retry_after = std::atoi(blocked->Header("retry-after").c_str());
  EXPECT_GE(retry_after, 1);
  EXPECT_LE(retry_after, 10);
  EXPECT_EQ(json::parse(blocked->body)["error"]["code"], "too_many_failed_logins");
  // Bearer tokens from that address wait too; an open endpoint does not care.
  EXPECT_EQ(Send("GET", "/api/v1/params", BearerHeader(kPilotToken))->status, 429);
  EXPECT_EQ(Send("GET", "/", "")->status, 200);
}

TEST_F(AuthTest, WrongBearerTokensGet429Too) {
  StartServer();
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(Send("GET", "/api/v1/params", BearerHeader("wrong-token-0123456789abc"))->status,
              401);
  const auto blocked = Send("GET", "/api/v1/params", BearerHeader(kPilotToken));
  ASSERT_TRUE(blocked);
  EXPECT_EQ(blocked->status, 429);
  EXPECT_FALSE(blocked->Header("retry-after").empty());
}

// GET /api/v1/session over real sockets: who is asking, never 401.
json SessionOf(const std::optional<HttpResponse>& response) {
  EXPECT_TRUE(response);
  if (!response) return nullptr;
  EXPECT_EQ(response->status, 200) << response->body;
  EXPECT_EQ(response->Header("access-control-allow-origin"), "");  // not for other sites
  EXPECT_EQ(response->Header("cache-control"), "no-store");
  return json::parse(response->body, nullptr, false);
}

TEST_F(AuthTest, SessionTellsTheRoleWithoutCredentialsToo) {
  for (bool open_reads : {false, true}) {
    SCOPED_TRACE(open_reads ? "open reads" : "closed reads");
    options_.access.open_reads = open_reads;
    StartServer();
    EXPECT_EQ(SessionOf(Send("GET", "/api/v1/session", "")), json({{"role", nullptr},
                                                                   {"via", nullptr},
                                                                   {"open_reads", open_reads},
                                                                   {"can_write", false}}));
    EXPECT_EQ(SessionOf(Send("GET", "/api/v1/session", BearerHeader(kPilotToken))),
              json({{"role", "pilot"},
                    {"via", "bearer"},
                    {"open_reads", open_reads},
                    {"can_write", true}}));
    EXPECT_EQ(SessionOf(Send("GET", "/api/v1/session", BearerHeader(kObserverToken))),
              json({{"role", "observer"},
                    {"via", "bearer"},
                    {"open_reads", open_reads},
                    {"can_write", false}}));
    StopServer();
  }
}

TEST_F(AuthTest, SessionTellsTheCookiesRole) {
  StartServer();
  const std::string pilot = Login(kPilotToken), observer = Login(kObserverToken);
  ASSERT_FALSE(pilot.empty());
  EXPECT_EQ(
      SessionOf(Send("GET", "/api/v1/session", pilot)),
      json({{"role", "pilot"}, {"via", "cookie"}, {"open_reads", false}, {"can_write", true}}));
  EXPECT_EQ(
      SessionOf(Send("GET", "/api/v1/session", observer)),
      json({{"role", "observer"}, {"via", "cookie"}, {"open_reads", false}, {"can_write", false}}));
  // The bearer token wins over the cookie, as on every route.
  EXPECT_EQ(SessionOf(Send("GET", "/api/v1/session", pilot + BearerHeader(kObserverToken)))["via"],
            "bearer");
  // After logout the same cookie is nobody.
  ASSERT_EQ(Send("DELETE", "/api/v1/session", pilot + Origin())->status, 204);
  EXPECT_EQ(SessionOf(Send("GET", "/api/v1/session", pilot))["role"], nullptr);
  const auto head = Send("HEAD", "/api/v1/session", observer);
  ASSERT_TRUE(head);
  EXPECT_EQ(head->status, 200);
  EXPECT_EQ(head->body, "");
}

// A wrong bearer token asking who it is gets role null, not 401 (the page shows "not signed
// in"), but it is a failed login all the same: otherwise this route would let anyone test
// tokens without the limit that every other route imposes.
TEST_F(AuthTest, SessionWithAWrongBearerTokenIsNobodyAndCountsAsAFailedLogin) {
  StartServer();
  for (int i = 0; i < 5; ++i) {
    SCOPED_TRACE(i);
    const auto response = Send("GET", "/api/v1/session", BearerHeader("wrong-token-0123456789abc"));
    EXPECT_EQ(
        SessionOf(response),
        json({{"role", nullptr}, {"via", nullptr}, {"open_reads", false}, {"can_write", false}}));
    EXPECT_EQ(response->Header("www-authenticate"), "");
  }
  const auto blocked = Send("GET", "/api/v1/session", BearerHeader(kPilotToken));
  ASSERT_TRUE(blocked);
  EXPECT_EQ(blocked->status, 429);
  EXPECT_FALSE(blocked->Header("retry-after").empty());
  EXPECT_EQ(json::parse(blocked->body)["error"]["code"], "too_many_failed_logins");
  // Without a token the same address still learns that it is nobody.
  EXPECT_EQ(SessionOf(Send("GET", "/api/v1/session", ""))["role"], nullptr);
  EXPECT_EQ(Send("GET", "/api/v1/params", BearerHeader(kPilotToken))->status, 429);
}

TEST_F(AuthTest, TokensNeverReachTheLog) {
  StartServer();
  const std::string cookie = Login(kPilotToken);
  Login(kObserverToken);
  Send("POST", "/api/v1/session", "Content-Type: application/json\r\n",
       R"({"token": "a-wrong-secret-0123456789"})", true);
  Send("GET", "/api/v1/params", BearerHeader("another-wrong-secret-0123"));
  Send("GET", "/api/v1/session", BearerHeader("a-third-wrong-secret-0123"));
  Send("GET", "/api/v1/params?token=url-secret-0123456789", "");
  Send("PATCH", "/api/v1/params",
       BearerHeader(kPilotToken) + "Content-Type: application/merge-patch+json\r\n",
       R"({"overlay": {"alpha": 0.2}})", true);
  Send("DELETE", "/api/v1/session", cookie + Origin());
  StopServer();
  const std::string log = Log();
  EXPECT_NE(log.find("session started"), std::string::npos) << log;
  EXPECT_NE(log.find("failed login"), std::string::npos) << log;
  for (const std::string& secret :
       {std::string(kPilotToken), std::string(kObserverToken), std::string("a-wrong-secret"),
        std::string("another-wrong-secret"), std::string("a-third-wrong-secret"),
        std::string("url-secret"), cookie.substr(cookie.find('=') + 1, 64)})
    EXPECT_EQ(log.find(secret), std::string::npos) << secret << " in\n" << log;
}

}  // namespace
}  // namespace rovdepth::net::testing
