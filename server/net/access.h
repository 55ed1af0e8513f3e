#pragma once
// Who may do what (issue 8 §4), decided in one place before any handler runs and free of lws, so
// that it can be unit-tested and fuzzed on its own (tests/net/access_test.cpp,
// tests/fuzz/access_fuzz.cpp).
//
// Two roles (net::Role): a pilot reads and writes, an observer only reads. Credentials are
//   - `Authorization: Bearer <token>` (scripts, curl), compared in constant time with both
//     configured tokens; or
//   - the `rovdepth_session` cookie that POST /api/v1/session hands out for a token sent in its
//     JSON body (browsers): HttpOnly, SameSite=Strict, Path=/. It cannot carry Secure: the
//     server speaks plain HTTP, and a Secure cookie would never be sent back.
// Tokens never travel in URLs (a `token` query parameter is refused by the route table) and are
// never logged. Every write needs the pilot (401 without credentials, 403 for an observer);
// reads need a role unless `open_reads`. A write authenticated by the cookie must carry an
// Origin that is the server's own (the Host it was asked for) or one of `allowed_origins`: the
// cookie is sent by the browser whatever page makes the request. Failed logins (a wrong bearer
// token, a wrong token posted to /api/v1/session) are counted per client address; past
// `login_failures_allowed` within `login_window_s` that address gets 429 with Retry-After.

#include <chrono>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "net/parameter_api.h"
#include "net/static_files.h"

namespace rovdepth::net {

// What a request needs, from the route table (request_route.h).
enum class Need {
  kNothing,   // the page, /shared/ files, the OpenAPI document
  kRead,      // GET/HEAD of /api/v1/* data and the streams
  kWrite,     // every other method of /api/v1/params* and /api/v1/presets*
  kSession,   // POST/DELETE /api/v1/session: login and logout (Origin checked, logins limited)
  kIdentify,  // GET/HEAD /api/v1/session: who the credentials are, never refused for lacking a
              // role (a wrong bearer token is a failed login all the same, see Check)
  kSocket,    // a WebSocket upgrade (/ws/v1/*): as kRead, and a page of another Origin is refused
              // (browsers always send Origin there; a cookie-authenticated socket must carry it)
};

inline constexpr std::string_view kSessionCookieName = "rovdepth_session";

struct AccessOptions {
  std::optional<std::string> pilot_token;     // none: nobody can write (every write is 401)
  std::optional<std::string> observer_token;  // none: no observer role
  bool open_reads = true;  // reads without credentials; main decides it from the config's
                           // access.open_reads ("loopback" = while bound to a loopback address)
  std::vector<std::string> allowed_origins;  // besides the server's own, e.g.
                                             // "http://192.168.1.5:8080" for a page elsewhere
  int session_lifetime_s = 12 * 3600;        // a cookie session ends this long after its login
  int max_sessions = 64;           // when full, a login ends the session closest to its end
  int login_failures_allowed = 5;  // failed logins per client address within the window ...
  int login_window_s = 10;         // ... after which that address gets 429 until it ends
  int max_tracked_clients = 1024;  // addresses with failures remembered (bounded memory)

  // Why these options cannot be used (a token that is not 16-256 characters of the bearer
  // token68 alphabet, the two tokens equal, a bound out of range, an origin not "http[s]://
  // host[:port]"), or nullopt.
  std::optional<std::string> Check() const;
};

// Equality of two byte strings whose time depends only on their lengths, never on where they
// first differ (a token guessed byte by byte through response times).
bool ConstantTimeEquals(std::string_view a, std::string_view b);

// The token of an `Authorization` header value "Bearer <token68>" (scheme case-insensitive), or
// nullopt for another scheme or a malformed value.
std::optional<std::string_view> BearerToken(std::string_view authorization);

// The value of cookie `name` in a `Cookie` header ("a=1; rovdepth_session=abc"), or nullopt.
std::optional<std::string_view> CookieValue(std::string_view cookie_header, std::string_view name);

// Whether a page of `origin` (the Origin header) may use this server's credentials: it is the
// server's own origin "http://" + `host` (the Host header the browser used; the default port 80
// and letter case do not matter) or one of options.allowed_origins. An empty or "null" origin is
// never allowed. Exported for the WebSocket upgrades too (issue 8 §4): a browser always sends
// Origin there, and a cookie-authenticated socket from another page must be refused.
bool OriginAllowed(std::string_view origin, std::string_view host, const AccessOptions& options);

// Whether `address` (an IPv4 or IPv6 literal) is a loopback address (127.0.0.0/8, ::1): main
// opens reads by default only then.
bool IsLoopbackAddress(std::string_view address);

// `bytes` bytes from the kernel's random source (getrandom, else /dev/urandom) as lower-case hex,
// or nullopt if neither gives them.
std::optional<std::string> RandomHex(size_t bytes);

// The request as far as access is concerned: header values, empty when absent.
struct AccessRequest {
  Need need = Need::kNothing;
  std::string_view authorization;
  std::string_view cookie;
  std::string_view origin;
  std::string_view host;
  std::string_view client_address;  // the peer's IP address, for the login limit
};

struct AccessDecision {
  std::optional<HttpError> refusal;  // 401, 403 or 429; nullopt: go ahead
  std::optional<Role> role;          // who it is; nullopt: nobody (an open read)
  bool by_cookie = false;            // the role came from the session cookie
  bool bearer_rejected = false;      // kIdentify: a bearer token was sent and is no role's
  bool www_authenticate = false;     // a 401: send `WWW-Authenticate: Bearer realm="rovdepth"`
  int retry_after_s = 0;             // a 429: send `Retry-After`
};

// A login's outcome (POST /api/v1/session).
struct LoginResult {
  std::optional<HttpError> refusal;  // 401 wrong token, 429 too many failures, 503 no randomness
  int retry_after_s = 0;
  Role role = Role::kObserver;
  std::string session_id;  // the cookie's value
  int lifetime_s = 0;      // its Max-Age
};

// The one place access is decided: sessions and the failed-login counts live here, bounded.
// Not thread-safe: the server calls it from its service thread only.
class AccessControl {
 public:
  using Clock = std::chrono::steady_clock;

  explicit AccessControl(AccessOptions options);

  // Decides `request` at `now`. Credentials are looked at only when the route needs something:
  // a bearer token first (a wrong one is a failed login: 401, or 429 once the address is over
  // its limit), else the session cookie (an unknown or ended session counts as none).
  // Need::kIdentify only tells the role: a wrong bearer token gives no role and no 401, but it
  // still counts as a failed login and an address over its limit still gets 429 — otherwise the
  // question "whose token is this?" would be an unlimited token-guessing oracle.
  AccessDecision Check(const AccessRequest& request, Clock::time_point now);

  // Starts a cookie session for `token` (the JSON body of POST /api/v1/session).
  LoginResult Login(std::string_view token, std::string_view client_address, Clock::time_point now);
  // Ends the session named by the cookie of `cookie_header`, if any; returns whether one ended.
  bool Logout(std::string_view cookie_header);

  // The Set-Cookie value that hands out `session_id` for `lifetime_s`, and the one that ends it.
  static std::string SessionCookie(std::string_view session_id, int lifetime_s);
  static std::string ExpiredSessionCookie();

  size_t session_count() const { return sessions_.size(); }
  size_t tracked_client_count() const { return failures_.size(); }
  const AccessOptions& options() const { return options_; }

 private:
  struct Session {
    Role role;
    Clock::time_point expires;
  };
  struct Failures {
    int count = 0;
    Clock::time_point window_start;
  };

  // The role `token` is, comparing it with both tokens every time.
  std::optional<Role> RoleOfToken(std::string_view token) const;
  // Seconds until `client` may try again, or 0 when it is not blocked.
  int BlockedForSeconds(std::string_view client, Clock::time_point now) const;
  void RecordFailure(std::string_view client, Clock::time_point now);
  std::optional<Role> SessionRole(std::string_view cookie_header, Clock::time_point now);
  HttpError TooManyFailures(int retry_after_s) const;

  const AccessOptions options_;
  std::map<std::string, Session, std::less<>> sessions_;
  std::map<std::string, Failures, std::less<>> failures_;
};

// Where the process environment is read (a function, so that tests give their own).
using EnvironmentLookup = std::function<std::optional<std::string>(const char* name)>;
EnvironmentLookup ProcessEnvironment();

struct LoadedTokens {
  std::optional<AccessOptions> access;  // tokens set (open_reads etc. at their defaults)
  std::string error;                    // why not, naming the variable or the file
};

// The pilot and observer tokens: from ROVDEPTH_PILOT_TOKEN / ROVDEPTH_OBSERVER_TOKEN when set,
// else from the token files (an empty path: that role has no token). A missing file is created
// with a fresh random token (32 bytes from the kernel, 64 hex characters), mode 0600, its folder
// made (0700) if need be; an existing one is read (surrounding white space dropped) and refused
// if others may read it or its token is unusable. Logs (log::Info, component "access") where
// each token came from, the file paths and whether they were created, never a token.
LoadedTokens LoadOrCreateTokens(const std::filesystem::path& pilot_file,
                                const std::filesystem::path& observer_file,
                                const EnvironmentLookup& environment);

}  // namespace rovdepth::net
