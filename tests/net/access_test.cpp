// The pure pieces of the REST side, without sockets: access.h (tokens, cookies, Origin, sessions,
// the login limit, token files), request_body.h (content type, size, chunked framing, JSON) and
// the new routes of DecideRoute.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "base/log.h"
#include "net/access.h"
#include "net/request_body.h"
#include "net/request_route.h"

namespace rovdepth::net {
namespace {

using Clock = AccessControl::Clock;
using std::chrono::seconds;

constexpr const char* kPilot = "pilot-token-0123456789abcdef";
constexpr const char* kObserver = "observer-token-0123456789abcdef";

AccessOptions Options() {
  AccessOptions options;
  options.pilot_token = kPilot;
  options.observer_token = kObserver;
  options.open_reads = false;
  return options;
}

AccessRequest Bearer(Need need, const std::string& token, const char* client = "10.0.0.1") {
  static std::string header;  // the request holds views: keep the header alive
  header = "Bearer " + token;
  AccessRequest request;
  request.need = need;
  request.authorization = header;
  request.client_address = client;
  return request;
}

TEST(ConstantTimeEquals, ComparesWholeStrings) {
  EXPECT_TRUE(ConstantTimeEquals("", ""));
  EXPECT_TRUE(ConstantTimeEquals(kPilot, kPilot));
  EXPECT_FALSE(ConstantTimeEquals(kPilot, "pilot-token-0123456789abcdeg"));  // last byte
  EXPECT_FALSE(ConstantTimeEquals(kPilot, "Pilot-token-0123456789abcdef"));  // first byte
  EXPECT_FALSE(ConstantTimeEquals(kPilot, "pilot-token"));                   // a prefix
  EXPECT_FALSE(ConstantTimeEquals("pilot-token", kPilot));
  EXPECT_FALSE(ConstantTimeEquals(std::string(kPilot) + '\0', kPilot));  // a NUL more
  EXPECT_FALSE(ConstantTimeEquals("", "a"));
}

TEST(BearerToken, TakesTheToken68OfTheBearerScheme) {
  EXPECT_EQ(BearerToken("Bearer abc.DEF_1-2~3+4/5=="), "abc.DEF_1-2~3+4/5==");
  EXPECT_EQ(BearerToken("bearer   tok  "), "tok");
  EXPECT_EQ(BearerToken("BEARER tok"), "tok");
  EXPECT_FALSE(BearerToken("Basic dXNlcjpwYXNz"));
  EXPECT_FALSE(BearerToken("Bearer"));
  EXPECT_FALSE(BearerToken("Bearer "));
  EXPECT_FALSE(BearerToken("Bearertok"));
  EXPECT_FALSE(BearerToken("Bearer a b"));
  EXPECT_FALSE(BearerToken("Bearer a=b"));
  EXPECT_FALSE(BearerToken("Bearer \"tok\""));
  EXPECT_FALSE(BearerToken(""));
}

TEST(CookieValue, FindsTheNamedCookie) {
  EXPECT_EQ(CookieValue("rovdepth_session=abc", "rovdepth_session"), "abc");
  EXPECT_EQ(CookieValue("a=1; rovdepth_session=abc; b=2", "rovdepth_session"), "abc");
  EXPECT_EQ(CookieValue("a=1;rovdepth_session=\"abc\"", "rovdepth_session"), "abc");
  EXPECT_EQ(CookieValue("x_rovdepth_session=1; rovdepth_session=2", "rovdepth_session"), "2");
  EXPECT_FALSE(CookieValue("a=1; b=2", "rovdepth_session"));
  EXPECT_FALSE(CookieValue("rovdepth_session", "rovdepth_session"));
  EXPECT_FALSE(CookieValue("", "rovdepth_session"));
}

TEST(OriginAllowed, OnlyTheServersOwnOriginOrAListedOne) {
  AccessOptions options;
  EXPECT_TRUE(OriginAllowed("http://127.0.0.1:8080", "127.0.0.1:8080", options));
  EXPECT_TRUE(OriginAllowed("http://ROV.local:8080", "rov.local:8080", options));
  EXPECT_TRUE(OriginAllowed("http://rov.local", "rov.local:80", options));
  EXPECT_TRUE(OriginAllowed("http://[::1]:8080", "[::1]:8080", options));
  EXPECT_FALSE(OriginAllowed("http://127.0.0.1:8081", "127.0.0.1:8080", options));
  EXPECT_FALSE(OriginAllowed("https://127.0.0.1:8080", "127.0.0.1:8080", options));
  EXPECT_FALSE(OriginAllowed("http://evil.example", "127.0.0.1:8080", options));
  EXPECT_FALSE(OriginAllowed("http://127.0.0.1:8080.evil.example", "127.0.0.1:8080", options));
  EXPECT_FALSE(OriginAllowed("null", "127.0.0.1:8080", options));
  EXPECT_FALSE(OriginAllowed("", "127.0.0.1:8080", options));
  EXPECT_FALSE(OriginAllowed("http://127.0.0.1:8080", "", options));
  EXPECT_FALSE(OriginAllowed("http://127.0.0.1:8080/", "127.0.0.1:8080", options));
  options.allowed_origins = {"http://dashboard.local:3000"};
  EXPECT_TRUE(OriginAllowed("http://dashboard.local:3000", "127.0.0.1:8080", options));
  EXPECT_FALSE(OriginAllowed("http://dashboard.local:3001", "127.0.0.1:8080", options));
}

TEST(IsLoopbackAddress, KnowsLoopbackFromTheRest) {
  for (const char* address : {"127.0.0.1", "127.1.2.3", "::1", "::ffff:127.0.0.1"})
    EXPECT_TRUE(IsLoopbackAddress(address)) << address;
  for (const char* address : {"0.0.0.0", "::", "192.168.1.5", "10.0.0.1", "128.0.0.1", "rov", ""})
    EXPECT_FALSE(IsLoopbackAddress(address)) << address;
}

TEST(RandomHex, GivesFreshLowerCaseHex) {
  std::set<std::string> seen;
  for (int i = 0; i < 100; ++i) {
    const auto hex = RandomHex(32);
    ASSERT_TRUE(hex);
    ASSERT_EQ(hex->size(), 64u);
    EXPECT_EQ(hex->find_first_not_of("0123456789abcdef"), std::string::npos);
    seen.insert(*hex);
  }
  EXPECT_EQ(seen.size(), 100u);
}

TEST(AccessOptions, CheckNamesWhatIsWrong) {
  EXPECT_FALSE(Options().Check());
  AccessOptions options = Options();
  options.pilot_token = "short";
  EXPECT_NE(options.Check().value_or("").find("pilot_token has 5 characters"), std::string::npos);
  options = Options();
  options.observer_token = kPilot;
  EXPECT_NE(options.Check().value_or("").find("equal"), std::string::npos);
  options = Options();
  options.pilot_token = "has spaces in it, sixteen+";
  EXPECT_TRUE(options.Check());
  options = Options();
  options.allowed_origins = {"dashboard.local"};
  EXPECT_TRUE(options.Check());
  options = Options();
  options.max_sessions = 0;
  EXPECT_NE(options.Check().value_or("").find("max_sessions"), std::string::npos);
  EXPECT_FALSE(AccessOptions{}.Check());  // no tokens at all is a valid (read-only) server
}

TEST(AccessControl, RolesFromBearerTokens) {
  AccessControl access(Options());
  const Clock::time_point now = Clock::now();
  AccessDecision decision = access.Check(Bearer(Need::kWrite, kPilot), now);
  EXPECT_FALSE(decision.refusal);
  EXPECT_EQ(decision.role, Role::kPilot);
  EXPECT_FALSE(decision.by_cookie);

  decision = access.Check(Bearer(Need::kRead, kObserver), now);
  EXPECT_FALSE(decision.refusal);
  EXPECT_EQ(decision.role, Role::kObserver);

  decision = access.Check(Bearer(Need::kWrite, kObserver), now);
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->status, 403);

  decision = access.Check(Bearer(Need::kRead, "pilot-token-0123456789abcdeX"), now);
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->status, 401);
  EXPECT_TRUE(decision.www_authenticate);

  AccessRequest nobody;
  nobody.need = Need::kRead;
  decision = access.Check(nobody, now);
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->status, 401);
  nobody.need = Need::kWrite;
  EXPECT_EQ(access.Check(nobody, now).refusal->status, 401);
  nobody.need = Need::kNothing;
  EXPECT_FALSE(access.Check(nobody, now).refusal);

  AccessRequest basic = nobody;
  basic.need = Need::kRead;
  basic.authorization = "Basic dXNlcjpwYXNz";
  EXPECT_EQ(access.Check(basic, now).refusal->status, 401);
}

TEST(AccessControl, OpenReadsNeedNoRoleButWritesStillDo) {
  AccessOptions options = Options();
  options.open_reads = true;
  AccessControl access(options);
  AccessRequest nobody;
  nobody.need = Need::kRead;
  const AccessDecision read = access.Check(nobody, Clock::now());
  EXPECT_FALSE(read.refusal);
  EXPECT_FALSE(read.role);
  nobody.need = Need::kWrite;
  EXPECT_EQ(access.Check(nobody, Clock::now()).refusal->status, 401);
  // A wrong token is still wrong, even where none is needed.
  EXPECT_EQ(
      access.Check(Bearer(Need::kRead, "wrong-token-0123456789"), Clock::now()).refusal->status,
      401);
}

TEST(AccessControl, NoPilotTokenMeansNobodyWrites) {
  AccessOptions options;
  options.observer_token = kObserver;
  AccessControl access(options);
  const AccessDecision decision = access.Check(Bearer(Need::kWrite, kObserver), Clock::now());
  EXPECT_EQ(decision.refusal->status, 403);
  AccessRequest nobody;
  nobody.need = Need::kWrite;
  EXPECT_NE(access.Check(nobody, Clock::now()).refusal->message.find("no pilot token"),
            std::string::npos);
}

TEST(AccessControl, CookieSessionsLiveUntilLogoutOrExpiry) {
  AccessOptions options = Options();
  options.session_lifetime_s = 3600;
  AccessControl access(options);
  const Clock::time_point start = Clock::now();
  const LoginResult login = access.Login(kPilot, "10.0.0.1", start);
  ASSERT_FALSE(login.refusal);
  EXPECT_EQ(login.role, Role::kPilot);
  EXPECT_EQ(login.session_id.size(), 64u);
  EXPECT_EQ(login.lifetime_s, 3600);
  const std::string cookie = "other=1; rovdepth_session=" + login.session_id;

  AccessRequest request;
  request.need = Need::kWrite;
  request.cookie = cookie;
  request.host = "127.0.0.1:8080";
  request.origin = "http://127.0.0.1:8080";
  AccessDecision decision = access.Check(request, start + seconds(10));
  EXPECT_FALSE(decision.refusal);
  EXPECT_EQ(decision.role, Role::kPilot);
  EXPECT_TRUE(decision.by_cookie);

  // Origin: another site's page, or none, may not use the cookie to write.
  request.origin = "http://evil.example";
  EXPECT_EQ(access.Check(request, start).refusal->status, 403);
  EXPECT_EQ(access.Check(request, start).refusal->code, "origin_refused");
  request.origin = "";
  EXPECT_EQ(access.Check(request, start).refusal->status, 403);
  request.origin = "http://127.0.0.1:8080";

  // Expired: as if there were no cookie.
  EXPECT_EQ(access.Check(request, start + seconds(3601)).refusal->status, 401);
  EXPECT_EQ(access.session_count(), 0u);

  const LoginResult again = access.Login(kPilot, "10.0.0.1", start);
  const std::string again_cookie = "rovdepth_session=" + again.session_id;
  request.cookie = again_cookie;
  EXPECT_FALSE(access.Check(request, start).refusal);
  EXPECT_TRUE(access.Logout(again_cookie));
  EXPECT_FALSE(access.Logout(again_cookie));
  EXPECT_EQ(access.Check(request, start).refusal->status, 401);

  // An observer's session reads but does not write.
  const LoginResult observer = access.Login(kObserver, "10.0.0.1", start);
  EXPECT_EQ(observer.role, Role::kObserver);
  const std::string observer_cookie = "rovdepth_session=" + observer.session_id;
  request.cookie = observer_cookie;
  EXPECT_EQ(access.Check(request, start).refusal->status, 403);
  request.need = Need::kRead;
  EXPECT_FALSE(access.Check(request, start).refusal);
}

TEST(AccessControl, SessionCountIsCapped) {
  AccessOptions options = Options();
  options.max_sessions = 3;
  AccessControl access(options);
  const Clock::time_point start = Clock::now();
  std::vector<std::string> ids;
  for (int i = 0; i < 5; ++i)
    ids.push_back(access.Login(kPilot, "10.0.0.1", start + seconds(i)).session_id);
  EXPECT_EQ(access.session_count(), 3u);
  AccessRequest request;
  request.need = Need::kRead;
  // The two that would end first were ended; the newest three live.
  for (int i = 0; i < 5; ++i) {
    const std::string cookie = "rovdepth_session=" + ids[static_cast<size_t>(i)];
    request.cookie = cookie;
    EXPECT_EQ(access.Check(request, start + seconds(5)).refusal.has_value(), i < 2) << i;
  }
}

TEST(AccessControl, FailedLoginsAreLimitedPerAddress) {
  AccessOptions options = Options();
  options.login_failures_allowed = 5;
  options.login_window_s = 10;
  AccessControl access(options);
  const Clock::time_point start = Clock::now();
  for (int i = 0; i < 5; ++i) {
    const LoginResult login = access.Login("wrong-token-0123456789", "10.0.0.1", start);
    ASSERT_TRUE(login.refusal);
    EXPECT_EQ(login.refusal->status, 401) << i;
  }
  // Blocked now, even with the right token, and bearer checks too.
  LoginResult blocked = access.Login(kPilot, "10.0.0.1", start + seconds(1));
  ASSERT_TRUE(blocked.refusal);
  EXPECT_EQ(blocked.refusal->status, 429);
  EXPECT_EQ(blocked.retry_after_s, 9);
  const AccessDecision bearer =
      access.Check(Bearer(Need::kRead, kPilot, "10.0.0.1"), start + seconds(2));
  EXPECT_EQ(bearer.refusal->status, 429);
  EXPECT_EQ(bearer.retry_after_s, 8);
  // Another address is not.
  EXPECT_FALSE(access.Login(kPilot, "10.0.0.2", start).refusal);
  // After the window the right token works again.
  EXPECT_FALSE(access.Login(kPilot, "10.0.0.1", start + seconds(10)).refusal);

  // Wrong bearer tokens count the same way.
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(access.Check(Bearer(Need::kRead, "wrong-token-0123456789", "10.0.0.3"), start)
                  .refusal->status,
              401);
  EXPECT_EQ(access.Check(Bearer(Need::kRead, kPilot, "10.0.0.3"), start).refusal->status, 429);
}

// GET /api/v1/session: the role without a refusal, but a wrong token is still a failed login.
TEST(AccessControl, IdentifyTellsTheRoleWithoutRefusing) {
  AccessOptions options = Options();
  options.login_failures_allowed = 3;
  AccessControl access(options);
  const Clock::time_point now = Clock::now();
  AccessDecision decision = access.Check(Bearer(Need::kIdentify, kPilot), now);
  EXPECT_FALSE(decision.refusal);
  EXPECT_EQ(decision.role, Role::kPilot);
  EXPECT_FALSE(decision.bearer_rejected);
  decision = access.Check(Bearer(Need::kIdentify, kObserver), now);
  EXPECT_EQ(decision.role, Role::kObserver);

  AccessRequest nobody;
  nobody.need = Need::kIdentify;
  decision = access.Check(nobody, now);
  EXPECT_FALSE(decision.refusal);  // closed reads: still no 401
  EXPECT_FALSE(decision.role);
  EXPECT_FALSE(decision.www_authenticate);

  const LoginResult login = access.Login(kObserver, "10.0.0.9", now);
  ASSERT_FALSE(login.refusal);
  const std::string cookie = std::string(kSessionCookieName) + "=" + login.session_id;
  nobody.cookie = cookie;
  decision = access.Check(nobody, now);
  EXPECT_EQ(decision.role, Role::kObserver);
  EXPECT_TRUE(decision.by_cookie);
  nobody.cookie = "rovdepth_session=0000";
  EXPECT_FALSE(access.Check(nobody, now).role);

  // Another scheme tries no token: nobody, nothing counted.
  nobody.cookie = {};
  nobody.authorization = "Basic dXNlcjpwYXNz";
  nobody.client_address = "10.0.0.1";
  for (int i = 0; i < 5; ++i) {
    decision = access.Check(nobody, now);
    EXPECT_FALSE(decision.refusal);
    EXPECT_FALSE(decision.role);
    EXPECT_TRUE(decision.bearer_rejected);
  }
  EXPECT_EQ(access.tracked_client_count(), 0u);

  // Wrong tokens: nobody, no 401, but each one counts; past the limit even the right one waits.
  for (int i = 0; i < 3; ++i) {
    decision = access.Check(Bearer(Need::kIdentify, "wrong-token-0123456789"), now);
    EXPECT_FALSE(decision.refusal) << i;
    EXPECT_FALSE(decision.role) << i;
    EXPECT_TRUE(decision.bearer_rejected) << i;
  }
  decision = access.Check(Bearer(Need::kIdentify, kPilot), now + seconds(1));
  ASSERT_TRUE(decision.refusal);
  EXPECT_EQ(decision.refusal->status, 429);
  EXPECT_EQ(decision.retry_after_s, 9);
  EXPECT_FALSE(decision.role);
  EXPECT_EQ(access.Login(kPilot, "10.0.0.1", now + seconds(1)).refusal->status, 429);
}

TEST(AccessControl, FailureMemoryIsBounded) {
  AccessOptions options = Options();
  options.max_tracked_clients = 100;
  AccessControl access(options);
  const Clock::time_point start = Clock::now();
  for (int i = 0; i < 10000; ++i)
    access.Login("wrong-token-0123456789",
                 "10.1." + std::to_string(i / 256) + "." + std::to_string(i % 256), start);
  EXPECT_LE(access.tracked_client_count(), 100u);
}

TEST(AccessControl, CookiesCarryTheRightAttributes) {
  const std::string cookie = AccessControl::SessionCookie("abc", 43200);
  EXPECT_EQ(cookie, "rovdepth_session=abc; HttpOnly; SameSite=Strict; Path=/; Max-Age=43200");
  EXPECT_EQ(AccessControl::ExpiredSessionCookie(),
            "rovdepth_session=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0");
}

TEST(AccessControl, SessionRouteRefusesForeignOrigins) {
  AccessControl access(Options());
  AccessRequest request;
  request.need = Need::kSession;
  request.host = "127.0.0.1:8080";
  EXPECT_FALSE(access.Check(request, Clock::now()).refusal);  // a script: no Origin
  request.origin = "http://127.0.0.1:8080";
  EXPECT_FALSE(access.Check(request, Clock::now()).refusal);
  request.origin = "http://evil.example";
  EXPECT_EQ(access.Check(request, Clock::now()).refusal->status, 403);
}

TEST(AccessControl, WebSocketUpgradesCheckTheOrigin) {
  AccessOptions options = Options();
  options.open_reads = true;
  AccessControl access(options);
  const Clock::time_point now = Clock::now();
  AccessRequest request;
  request.need = Need::kSocket;
  request.host = "127.0.0.1:8080";
  EXPECT_FALSE(access.Check(request, now).refusal);  // a script, no Origin, open reads
  request.origin = "http://127.0.0.1:8080";
  EXPECT_FALSE(access.Check(request, now).refusal);
  request.origin = "http://evil.example";
  EXPECT_EQ(access.Check(request, now).refusal->code, "origin_refused");
  // A cookie-authenticated socket must come from the page.
  const LoginResult login = access.Login(kObserver, "10.0.0.1", now);
  const std::string cookie = "rovdepth_session=" + login.session_id;
  request.cookie = cookie;
  request.origin = "";
  EXPECT_EQ(access.Check(request, now).refusal->status, 403);
  request.origin = "http://127.0.0.1:8080";
  const AccessDecision decision = access.Check(request, now);
  EXPECT_FALSE(decision.refusal);
  EXPECT_EQ(decision.role, Role::kObserver);
  // Closed reads: a role first.
  AccessControl closed(Options());
  AccessRequest anonymous;
  anonymous.need = Need::kSocket;
  anonymous.origin = "http://127.0.0.1:8080";
  anonymous.host = "127.0.0.1:8080";
  EXPECT_EQ(closed.Check(anonymous, now).refusal->status, 401);
}

// Token files and the environment.
class TokenFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("rovdepth_tokens_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    log::SetSink([this](std::string_view line) { log_.emplace_back(line); });
  }
  void TearDown() override {
    log::SetSink({});
    std::filesystem::remove_all(dir_);
  }
  static std::string Read(const std::filesystem::path& file) {
    std::ifstream in(file);
    return std::string(std::istreambuf_iterator<char>(in), {});
  }
  std::string AllLog() const {
    std::string all;
    for (const std::string& line : log_) all += line + "\n";
    return all;
  }
  std::filesystem::path dir_;
  std::vector<std::string> log_;
};

EnvironmentLookup NoEnvironment() {
  return [](const char*) -> std::optional<std::string> { return std::nullopt; };
}

TEST_F(TokenFilesTest, FilesAreCreated0600WithRandomTokensAndReusedNextStart) {
  const auto pilot_file = dir_ / "state" / "pilot.token";
  const auto observer_file = dir_ / "state" / "observer.token";
  const LoadedTokens first = LoadOrCreateTokens(pilot_file, observer_file, NoEnvironment());
  ASSERT_TRUE(first.access) << first.error;
  ASSERT_TRUE(first.access->pilot_token && first.access->observer_token);
  EXPECT_EQ(first.access->pilot_token->size(), 64u);
  EXPECT_NE(*first.access->pilot_token, *first.access->observer_token);
  EXPECT_EQ(Read(pilot_file), *first.access->pilot_token + "\n");
  struct stat info {};
  ASSERT_EQ(::stat(pilot_file.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
  ASSERT_EQ(::stat(observer_file.c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0777, 0600u);
  ASSERT_EQ(::stat((dir_ / "state").c_str(), &info), 0);
  EXPECT_EQ(info.st_mode & 0077, 0u);

  const LoadedTokens second = LoadOrCreateTokens(pilot_file, observer_file, NoEnvironment());
  ASSERT_TRUE(second.access) << second.error;
  EXPECT_EQ(second.access->pilot_token, first.access->pilot_token);
  EXPECT_EQ(second.access->observer_token, first.access->observer_token);

  // The paths are logged, the tokens never.
  const std::string log = AllLog();
  EXPECT_NE(log.find(pilot_file.string()), std::string::npos) << log;
  EXPECT_NE(log.find("created"), std::string::npos) << log;
  EXPECT_EQ(log.find(*first.access->pilot_token), std::string::npos) << log;
  EXPECT_EQ(log.find(*first.access->observer_token), std::string::npos) << log;
}

TEST_F(TokenFilesTest, EnvironmentWinsAndFilesAreLeftAlone) {
  const auto pilot_file = dir_ / "pilot.token";
  const std::map<std::string, std::string> environment = {
      {"ROVDEPTH_PILOT_TOKEN", "env-pilot-token-0123456789"},
      {"ROVDEPTH_OBSERVER_TOKEN", "env-observer-token-0123456789"}};
  const LoadedTokens loaded = LoadOrCreateTokens(
      pilot_file, dir_ / "observer.token", [&](const char* name) -> std::optional<std::string> {
        const auto it = environment.find(name);
        return it == environment.end() ? std::nullopt : std::optional(it->second);
      });
  ASSERT_TRUE(loaded.access) << loaded.error;
  EXPECT_EQ(loaded.access->pilot_token, "env-pilot-token-0123456789");
  EXPECT_EQ(loaded.access->observer_token, "env-observer-token-0123456789");
  EXPECT_FALSE(std::filesystem::exists(pilot_file));
  EXPECT_NE(AllLog().find("ROVDEPTH_PILOT_TOKEN"), std::string::npos);
  EXPECT_EQ(AllLog().find("env-pilot-token"), std::string::npos);
}

TEST_F(TokenFilesTest, UnusableTokensAreRefusedNamingTheSource) {
  auto only_pilot = [](std::string value) {
    return [value](const char* name) -> std::optional<std::string> {
      if (std::string(name) == "ROVDEPTH_PILOT_TOKEN") return value;
      return std::nullopt;
    };
  };
  LoadedTokens loaded = LoadOrCreateTokens({}, {}, only_pilot("short"));
  EXPECT_FALSE(loaded.access);
  EXPECT_NE(loaded.error.find("ROVDEPTH_PILOT_TOKEN has 5 characters"), std::string::npos)
      << loaded.error;
  EXPECT_EQ(loaded.error.find("short"), std::string::npos);  // the value is not shown

  std::filesystem::create_directories(dir_);
  const auto loose = dir_ / "loose.token";
  std::ofstream(loose) << "loose-token-0123456789abcdef\n";
  ::chmod(loose.c_str(), 0644);
  loaded = LoadOrCreateTokens(loose, {}, NoEnvironment());
  EXPECT_FALSE(loaded.access);
  EXPECT_NE(loaded.error.find("mode 0644"), std::string::npos) << loaded.error;
  EXPECT_NE(loaded.error.find(loose.string()), std::string::npos);

  const auto empty = dir_ / "empty.token";
  std::ofstream(empty) << "\n";
  ::chmod(empty.c_str(), 0600);
  loaded = LoadOrCreateTokens(empty, {}, NoEnvironment());
  EXPECT_FALSE(loaded.access);
  EXPECT_NE(loaded.error.find("has 0 characters"), std::string::npos) << loaded.error;

  // The same token for both roles.
  const auto same = dir_ / "same.token";
  std::ofstream(same) << "same-token-0123456789abcdef";
  ::chmod(same.c_str(), 0600);
  loaded = LoadOrCreateTokens(same, same, NoEnvironment());
  EXPECT_FALSE(loaded.access);
  EXPECT_NE(loaded.error.find("equal"), std::string::npos);

  // No files and no environment: a server without roles (reads only, if open).
  loaded = LoadOrCreateTokens({}, {}, NoEnvironment());
  ASSERT_TRUE(loaded.access);
  EXPECT_FALSE(loaded.access->pilot_token);
  EXPECT_FALSE(loaded.access->observer_token);
}

// request_body.h

TEST(MediaTypeIs, TypeAndSubtypeWithUtf8Parameters) {
  EXPECT_TRUE(MediaTypeIs("application/json", "application/json"));
  EXPECT_TRUE(MediaTypeIs(" Application/JSON ", "application/json"));
  EXPECT_TRUE(MediaTypeIs("application/json; charset=utf-8", "application/json"));
  EXPECT_TRUE(MediaTypeIs("application/json;charset=\"UTF-8\"", "application/json"));
  EXPECT_TRUE(MediaTypeIs("application/json; profile=x", "application/json"));
  EXPECT_FALSE(MediaTypeIs("application/json; charset=iso-8859-1", "application/json"));
  EXPECT_FALSE(MediaTypeIs("application/jsonx", "application/json"));
  EXPECT_FALSE(MediaTypeIs("application/merge-patch+json", "application/json"));
  EXPECT_FALSE(MediaTypeIs("text/json", "application/json"));
  EXPECT_FALSE(MediaTypeIs("", "application/json"));
  EXPECT_FALSE(MediaTypeIs("application/json; junk", "application/json"));
}

TEST(CheckBodyHead, TypeThenFramingThenSize) {
  const char* json = "application/json";
  EXPECT_FALSE(CheckBodyHead(json, "10", "", json, 100));
  EXPECT_FALSE(CheckBodyHead(json, "100", "", json, 100));
  EXPECT_EQ(CheckBodyHead(json, "101", "", json, 100)->status, 413);
  EXPECT_EQ(CheckBodyHead(json, "99999999999999999999999", "", json, 100)->status, 413);
  EXPECT_EQ(CheckBodyHead(json, "12a", "", json, 100)->status, 400);
  EXPECT_EQ(CheckBodyHead(json, "-1", "", json, 100)->status, 400);
  EXPECT_EQ(CheckBodyHead("text/plain", "10", "", json, 100)->status, 415);
  EXPECT_EQ(CheckBodyHead("", "10", "", json, 100)->status, 415);
  EXPECT_FALSE(CheckBodyHead(json, "", "chunked", json, 100));
  EXPECT_FALSE(CheckBodyHead(json, "", "Chunked", json, 100));
  EXPECT_EQ(CheckBodyHead(json, "", "gzip, chunked", json, 100)->status, 400);
  EXPECT_EQ(CheckBodyHead(json, "10", "chunked", json, 100)->status, 400);
}

TEST(ChunkedBodyDecoder, DecodesAcrossAnySplit) {
  const std::string framed =
      "4\r\nWiki\r\n5;ext=1\r\npedia\r\nE\r\n in\r\n\r\nchunks.\r\n0\r\nX-Trailer: 1\r\n\r\n";
  for (size_t split = 1; split <= 7; ++split) {
    ChunkedBodyDecoder decoder(1000);
    std::string body;
    ChunkedBodyDecoder::Result result = ChunkedBodyDecoder::Result::kMore;
    for (size_t i = 0; i < framed.size(); i += split) {
      ASSERT_EQ(result, ChunkedBodyDecoder::Result::kMore) << split;
      result = decoder.Feed(std::string_view(framed).substr(i, split), body);
    }
    EXPECT_EQ(result, ChunkedBodyDecoder::Result::kDone) << split;
    EXPECT_EQ(body, "Wikipedia in\r\n\r\nchunks.") << split;
  }
}

TEST(ChunkedBodyDecoder, RefusesTooLargeBeforeTheData) {
  ChunkedBodyDecoder decoder(10);
  std::string body;
  EXPECT_EQ(decoder.Feed("8\r\n12345678\r\n", body), ChunkedBodyDecoder::Result::kMore);
  EXPECT_EQ(decoder.Feed("3\r\n", body), ChunkedBodyDecoder::Result::kTooLarge);
  EXPECT_EQ(body, "12345678");
  EXPECT_EQ(decoder.Feed("abc", body), ChunkedBodyDecoder::Result::kTooLarge);
  ChunkedBodyDecoder huge(10);
  EXPECT_EQ(huge.Feed("ffffffffffffffffffff\r\n", body), ChunkedBodyDecoder::Result::kMalformed);
}

TEST(ChunkedBodyDecoder, RefusesBrokenFraming) {
  for (const char* framed : {"x\r\n", "\r\n", "3\r\nabcd\r\n", ";\r\n"}) {
    ChunkedBodyDecoder decoder(100);
    std::string body;
    EXPECT_EQ(decoder.Feed(framed, body), ChunkedBodyDecoder::Result::kMalformed) << framed;
    EXPECT_FALSE(decoder.error().empty());
  }
  ChunkedBodyDecoder decoder(100);
  std::string body;
  EXPECT_EQ(decoder.Feed(std::string(2000, '1'), body), ChunkedBodyDecoder::Result::kMalformed);
}

TEST(ParseJsonBody, DocumentsOrTheBytePosition) {
  auto parsed = ParseJsonBody(R"({"a": [1, 2, {"b": null}]})");
  ASSERT_TRUE(std::holds_alternative<nlohmann::json>(parsed));
  EXPECT_EQ(std::get<nlohmann::json>(parsed)["a"][2]["b"], nullptr);

  parsed = ParseJsonBody(R"({"a": 1,})");
  ASSERT_TRUE(std::holds_alternative<JsonBodyError>(parsed));
  EXPECT_EQ(std::get<JsonBodyError>(parsed).error.status, 400);
  EXPECT_EQ(std::get<JsonBodyError>(parsed).at_byte, 8u);

  parsed = ParseJsonBody("{\"a\": \"\xc3\x28\"}");  // an invalid UTF-8 sequence
  ASSERT_TRUE(std::holds_alternative<JsonBodyError>(parsed));
  EXPECT_TRUE(std::get<JsonBodyError>(parsed).at_byte.has_value());

  parsed = ParseJsonBody(R"({"a": {"b": 1, "b": 2}})");
  ASSERT_TRUE(std::holds_alternative<JsonBodyError>(parsed));
  EXPECT_NE(std::get<JsonBodyError>(parsed).error.message.find("\"b\" is given twice"),
            std::string::npos);
  // The same key in two objects is fine.
  EXPECT_TRUE(
      std::holds_alternative<nlohmann::json>(ParseJsonBody(R"({"a": {"b": 1}, "c": {"b": 2}})")));

  EXPECT_TRUE(std::holds_alternative<JsonBodyError>(ParseJsonBody("")));
  EXPECT_TRUE(std::holds_alternative<JsonBodyError>(ParseJsonBody("{} {}")));
  EXPECT_TRUE(std::holds_alternative<JsonBodyError>(ParseJsonBody("/* c */ {}")));
  EXPECT_TRUE(std::holds_alternative<nlohmann::json>(
      ParseJsonBody(std::string(64, '[') + std::string(64, ']'))));
  EXPECT_TRUE(std::holds_alternative<JsonBodyError>(
      ParseJsonBody(std::string(65, '[') + std::string(65, ']'))));
}

// request_route.h: the new routes.

RouteDecision Decide(Method method, std::string_view path, bool token_in_query = false) {
  RequestHead head;
  head.method = method;
  head.path = path;
  head.token_in_query = token_in_query;
  return DecideRoute(head, 2048);
}

TEST(DecideRoute, ParameterRoutesNeedReadOrWrite) {
  const struct {
    Method method;
    const char* path;
    RouteHandler handler;
    Need need;
    const char* body_type;
  } cases[] = {
      {Method::kGet, "/api/v1/params", RouteHandler::kParams, Need::kRead, ""},
      {Method::kHead, "/api/v1/params", RouteHandler::kParams, Need::kRead, ""},
      {Method::kPatch, "/api/v1/params", RouteHandler::kParams, Need::kWrite,
       "application/merge-patch+json"},
      {Method::kGet, "/api/v1/params/schema", RouteHandler::kParamsSchema, Need::kRead, ""},
      {Method::kGet, "/api/v1/params/history", RouteHandler::kParamsHistory, Need::kRead, ""},
      {Method::kGet, "/api/v1/presets", RouteHandler::kPresets, Need::kRead, ""},
      {Method::kGet, "/api/v1/presets/clear-water", RouteHandler::kPreset, Need::kRead, ""},
      {Method::kPut, "/api/v1/presets/clear-water", RouteHandler::kPreset, Need::kWrite,
       "application/json"},
      {Method::kDelete, "/api/v1/presets/clear-water", RouteHandler::kPreset, Need::kWrite, ""},
      {Method::kPost, "/api/v1/presets/turbid/apply", RouteHandler::kPresetApply, Need::kWrite, ""},
      {Method::kPost, "/api/v1/session", RouteHandler::kSession, Need::kSession,
       "application/json"},
      {Method::kDelete, "/api/v1/session", RouteHandler::kSession, Need::kSession, ""},
      {Method::kGet, "/api/v1/session", RouteHandler::kSession, Need::kIdentify, ""},
      {Method::kHead, "/api/v1/session", RouteHandler::kSession, Need::kIdentify, ""},
      {Method::kGet, "/api/v1/openapi.json", RouteHandler::kOpenApi, Need::kNothing, ""},
      {Method::kGet, "/api/v1/calibration", RouteHandler::kCalibration, Need::kRead, ""},
      {Method::kPost, "/api/v1/calibration/capture", RouteHandler::kCalibrationAction, Need::kWrite,
       "application/json"},
      {Method::kGet, "/api/v1/status", RouteHandler::kStatus, Need::kRead, ""},
      {Method::kGet, "/stream/overlay.mjpg", RouteHandler::kOverlayStream, Need::kRead, ""},
      {Method::kGet, "/index.html", RouteHandler::kWebFile, Need::kNothing, ""},
      {Method::kGet, "/shared/status.schema.json", RouteHandler::kSharedFile, Need::kNothing, ""},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(std::string(MethodName(c.method)) + " " + c.path);
    const RouteDecision decision = Decide(c.method, c.path);
    ASSERT_FALSE(decision.error) << decision.error->message;
    EXPECT_EQ(decision.handler, c.handler);
    EXPECT_EQ(decision.need, c.need);
    EXPECT_EQ(decision.body_type, c.body_type);
    // A body that is read leaves the connection open.
    EXPECT_EQ(decision.close_after, std::string_view(c.body_type).empty() &&
                                        (c.method == Method::kPost || c.method == Method::kPut ||
                                         c.method == Method::kPatch));
  }
  EXPECT_EQ(Decide(Method::kPost, "/api/v1/presets/turbid/apply").name, "turbid");
  EXPECT_EQ(Decide(Method::kGet, "/api/v1/presets/a.b_c-D9").name, "a.b_c-D9");
  EXPECT_EQ(Decide(Method::kPost, "/api/v1/calibration/run").name, "run");
  // The calibration's actions are writes only; the state is read at /api/v1/calibration.
  EXPECT_EQ(Decide(Method::kGet, "/api/v1/calibration/run").error->status, 405);
  EXPECT_EQ(Decide(Method::kPost, "/api/v1/calibration").error->status, 405);
  EXPECT_EQ(Decide(Method::kPost, "/api/v1/calibration/a/b").error->status, 404);
}

TEST(DecideRoute, PresetNamesAreChecked) {
  EXPECT_FALSE(Decide(Method::kGet, "/api/v1/presets/" + std::string(64, 'x')).error);
  for (const std::string& path :
       {"/api/v1/presets/" + std::string(65, 'x'), std::string("/api/v1/presets/a b"),
        std::string("/api/v1/presets/a:b"), std::string("/api/v1/presets/"),
        std::string("/api/v1/presets/a/b"), std::string("/api/v1/presets//apply")}) {
    const RouteDecision decision = Decide(Method::kGet, path);
    ASSERT_TRUE(decision.error) << path;
    EXPECT_EQ(decision.error->status, 404) << path;
  }
}

TEST(DecideRoute, CredentialsInTheQueryAreRefused) {
  EXPECT_EQ(Decide(Method::kGet, "/api/v1/status", true).error->status, 400);
  EXPECT_EQ(Decide(Method::kGet, "/api/v1/status", true).error->code, "token_in_url");
  EXPECT_TRUE(IsCredentialQueryParameter("token=abc"));
  EXPECT_TRUE(IsCredentialQueryParameter("TOKEN"));
  EXPECT_TRUE(IsCredentialQueryParameter("access_token=x"));
  EXPECT_TRUE(IsCredentialQueryParameter("session=x"));
  EXPECT_FALSE(IsCredentialQueryParameter("tokens=1"));
  EXPECT_FALSE(IsCredentialQueryParameter("fps=2"));
  EXPECT_FALSE(IsCredentialQueryParameter("x=token"));
}

}  // namespace
}  // namespace rovdepth::net
