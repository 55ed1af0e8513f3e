#include "net/access.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "base/log.h"

namespace rovdepth::net {
namespace {

constexpr size_t kMinTokenBytes = 16, kMaxTokenBytes = 256;
constexpr size_t kGeneratedTokenBytes = 32;  // 256 bits, as 64 hex characters
constexpr size_t kSessionIdBytes = 32;

char Lower(char c) { return c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c; }

bool EqualsIgnoringCase(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (size_t i = 0; i < a.size(); ++i)
    if (Lower(a[i]) != Lower(b[i])) return false;
  return true;
}

std::string_view TrimSpaces(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t')) text.remove_suffix(1);
  return text;
}

// RFC 7235 token68: the characters a bearer token may have (then '=' padding at the end).
bool IsToken68Char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
         c == '.' || c == '_' || c == '~' || c == '+' || c == '/';
}

bool IsToken68(std::string_view text) {
  size_t i = 0;
  while (i < text.size() && IsToken68Char(text[i])) ++i;
  if (i == 0) return false;
  while (i < text.size() && text[i] == '=') ++i;
  return i == text.size();
}

// Why `token` cannot be a role's token, or nullopt. `what` names where it came from; the token
// itself is never part of the message.
std::optional<std::string> TokenProblem(std::string_view token, const std::string& what) {
  if (token.size() < kMinTokenBytes || token.size() > kMaxTokenBytes)
    return what + " has " + std::to_string(token.size()) + " characters; a token has " +
           std::to_string(kMinTokenBytes) + " to " + std::to_string(kMaxTokenBytes);
  if (!IsToken68(token))
    return what +
           " has a character a bearer token cannot carry (allowed: A-Z a-z 0-9 - . _ ~ + / and "
           "trailing =)";
  return std::nullopt;
}

// "scheme://host[:port]" lower-cased, with ":80" dropped for http and ":443" for https; nullopt
// when `origin` is not of that form.
std::optional<std::string> NormalisedOrigin(std::string_view origin) {
  std::string scheme;
  if (origin.size() > 7 && EqualsIgnoringCase(origin.substr(0, 7), "http://")) {
    scheme = "http";
    origin.remove_prefix(7);
  } else if (origin.size() > 8 && EqualsIgnoringCase(origin.substr(0, 8), "https://")) {
    scheme = "https";
    origin.remove_prefix(8);
  } else {
    return std::nullopt;
  }
  std::string authority;
  for (char c : origin) {
    const bool allowed = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
                         (c >= '0' && c <= '9') || c == '-' || c == '.' || c == ':' || c == '[' ||
                         c == ']';
    if (!allowed) return std::nullopt;
    authority.push_back(Lower(c));
  }
  const std::string default_port = scheme == "http" ? ":80" : ":443";
  if (authority.ends_with(default_port) && authority.find(']') != authority.size() - 1)
    authority.resize(authority.size() - default_port.size());
  if (authority.empty() || authority.front() == ':') return std::nullopt;
  return scheme + "://" + authority;
}

bool FillRandom(unsigned char* out, size_t size) {
  size_t got = 0;
  while (got < size) {
    const ssize_t n = ::getrandom(out + got, size - got, 0);
    if (n > 0) {
      got += static_cast<size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;
    }
  }
  if (got == size) return true;
  // A kernel without getrandom: the device it reads from.
  const int fd = ::open("/dev/urandom", O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  got = 0;
  while (got < size) {
    const ssize_t n = ::read(fd, out + got, size - got);
    if (n <= 0 && errno != EINTR) break;
    if (n > 0) got += static_cast<size_t>(n);
  }
  ::close(fd);
  return got == size;
}

struct TokenOutcome {
  std::optional<std::string> token;
  std::string error;
};

std::string ModeText(mode_t mode) {
  std::ostringstream text;
  text << '0' << std::oct << (mode & 0777);
  return text.str();
}

// The token of `file` (role `role_name`): read, or created with a random token.
TokenOutcome TokenFromFile(const std::filesystem::path& file, const char* role_name) {
  const std::string what = std::string(role_name) + " token file " + file.string();
  std::error_code error;
  if (!file.parent_path().empty() && !std::filesystem::exists(file.parent_path(), error)) {
    std::filesystem::create_directories(file.parent_path(), error);
    if (error)
      return {std::nullopt, "cannot create the folder of the " + what + ": " + error.message()};
    ::chmod(file.parent_path().c_str(), 0700);
  }
  int fd = ::open(file.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC | O_NOFOLLOW, 0600);
  if (fd >= 0) {
    const std::optional<std::string> token = RandomHex(kGeneratedTokenBytes);
    std::string content = token ? *token + "\n" : std::string();
    bool written = token.has_value();
    for (size_t offset = 0; written && offset < content.size();) {
      const ssize_t n = ::write(fd, content.data() + offset, content.size() - offset);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0)
        written = false;
      else
        offset += static_cast<size_t>(n);
    }
    written = written && ::fsync(fd) == 0;
    ::close(fd);
    if (!written) {
      ::unlink(file.c_str());
      return {std::nullopt, "cannot write the " + what + ": " +
                                (token ? std::strerror(errno) : "no random bytes from the kernel")};
    }
    log::Info("access", role_name, " token: created ", file.string(),
              " (mode 0600; give its content to the ", role_name, "s)");
    return {token, {}};
  }
  if (errno != EEXIST)
    return {std::nullopt, "cannot create the " + what + ": " + std::strerror(errno)};

  fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW);
  if (fd < 0) return {std::nullopt, "cannot read the " + what + ": " + std::strerror(errno)};
  struct stat info {};
  if (::fstat(fd, &info) != 0 || !S_ISREG(info.st_mode)) {
    ::close(fd);
    return {std::nullopt, "the " + what + " is not a regular file"};
  }
  if (info.st_mode & 077) {
    ::close(fd);
    return {std::nullopt, "the " + what + " may be read by others (mode " + ModeText(info.st_mode) +
                              "): chmod 600 " + file.string()};
  }
  std::string content;
  char buffer[512];
  while (content.size() <= kMaxTokenBytes + 64) {
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    content.append(buffer, static_cast<size_t>(n));
  }
  ::close(fd);
  std::string_view token = content;
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.front())))
    token.remove_prefix(1);
  while (!token.empty() && std::isspace(static_cast<unsigned char>(token.back())))
    token.remove_suffix(1);
  if (auto problem = TokenProblem(token, "the " + what))
    return {std::nullopt, *problem + " (delete it to have a new one made)"};
  log::Info("access", role_name, " token: from ", file.string());
  return {std::string(token), {}};
}

TokenOutcome TokenFor(const char* role_name, const char* variable,
                      const std::filesystem::path& file, const EnvironmentLookup& environment) {
  if (std::optional<std::string> value = environment ? environment(variable) : std::nullopt) {
    if (auto problem = TokenProblem(*value, variable)) return {std::nullopt, *problem};
    log::Info("access", role_name, " token: from ", variable);
    return {std::move(value), {}};
  }
  if (file.empty()) {
    log::Info("access", role_name, " token: none (neither ", variable, " nor a token file)");
    return {};
  }
  return TokenFromFile(file, role_name);
}

}  // namespace

std::optional<std::string> AccessOptions::Check() const {
  std::ostringstream why;
  if (pilot_token)
    if (auto problem = TokenProblem(*pilot_token, "pilot_token")) return problem;
  if (observer_token)
    if (auto problem = TokenProblem(*observer_token, "observer_token")) return problem;
  if (pilot_token && observer_token && *pilot_token == *observer_token)
    return "pilot_token and observer_token are equal: an observer could write";
  for (const std::string& origin : allowed_origins)
    if (!NormalisedOrigin(origin))
      return "allowed_origins has \"" + origin + "\", which is not http[s]://host[:port]";
  if (session_lifetime_s < 1 || session_lifetime_s > 7 * 24 * 3600)
    why << "session_lifetime_s = " << session_lifetime_s << " is outside 1 .. 604800";
  else if (max_sessions < 1 || max_sessions > 4096)
    why << "max_sessions = " << max_sessions << " is outside 1 .. 4096";
  else if (login_failures_allowed < 1 || login_failures_allowed > 1000)
    why << "login_failures_allowed = " << login_failures_allowed << " is outside 1 .. 1000";
  else if (login_window_s < 1 || login_window_s > 3600)
    why << "login_window_s = " << login_window_s << " is outside 1 .. 3600";
  else if (max_tracked_clients < 1 || max_tracked_clients > 1 << 20)
    why << "max_tracked_clients = " << max_tracked_clients << " is outside 1 .. 1048576";
  else
    return std::nullopt;
  return why.str();
}

bool ConstantTimeEquals(std::string_view a, std::string_view b) {
  // Every byte of the longer string is looked at; the lengths may show, the content may not.
  const size_t n = std::max(a.size(), b.size());
  unsigned difference = a.size() == b.size() ? 0u : 1u;
  for (size_t i = 0; i < n; ++i) {
    const unsigned char x = i < a.size() ? static_cast<unsigned char>(a[i]) : 0;
    const unsigned char y = i < b.size() ? static_cast<unsigned char>(b[i]) : 0;
    difference |= static_cast<unsigned>(x ^ y);
  }
  // volatile: keep the compiler from turning the loop into an early-exit comparison.
  volatile unsigned result = difference;
  return result == 0;
}

std::optional<std::string_view> BearerToken(std::string_view authorization) {
  authorization = TrimSpaces(authorization);
  constexpr std::string_view kScheme = "bearer";
  if (authorization.size() <= kScheme.size() ||
      !EqualsIgnoringCase(authorization.substr(0, kScheme.size()), kScheme) ||
      authorization[kScheme.size()] != ' ')
    return std::nullopt;
  const std::string_view token = TrimSpaces(authorization.substr(kScheme.size()));
  if (!IsToken68(token)) return std::nullopt;
  return token;
}

std::optional<std::string_view> CookieValue(std::string_view cookie_header, std::string_view name) {
  while (!cookie_header.empty()) {
    const size_t end = std::min(cookie_header.find(';'), cookie_header.size());
    const std::string_view pair = TrimSpaces(cookie_header.substr(0, end));
    cookie_header.remove_prefix(std::min(end + 1, cookie_header.size()));
    const size_t equals = pair.find('=');
    if (equals == std::string_view::npos || TrimSpaces(pair.substr(0, equals)) != name) continue;
    std::string_view value = TrimSpaces(pair.substr(equals + 1));
    if (value.size() >= 2 && value.front() == '"' && value.back() == '"')
      value = value.substr(1, value.size() - 2);
    return value;
  }
  return std::nullopt;
}

bool OriginAllowed(std::string_view origin, std::string_view host, const AccessOptions& options) {
  const std::optional<std::string> asked = NormalisedOrigin(TrimSpaces(origin));
  if (!asked) return false;
  host = TrimSpaces(host);
  if (!host.empty()) {
    if (const auto own = NormalisedOrigin("http://" + std::string(host)); own && *own == *asked)
      return true;
  }
  for (const std::string& allowed : options.allowed_origins)
    if (const auto normalised = NormalisedOrigin(allowed); normalised && *normalised == *asked)
      return true;
  return false;
}

bool IsLoopbackAddress(std::string_view address) {
  const std::string text(address);
  in_addr v4{};
  in6_addr v6{};
  if (inet_pton(AF_INET, text.c_str(), &v4) == 1) return (ntohl(v4.s_addr) >> 24) == 127;
  if (inet_pton(AF_INET6, text.c_str(), &v6) == 1) {
    if (IN6_IS_ADDR_LOOPBACK(&v6)) return true;
    // ::ffff:127.x.y.z, an IPv4 loopback address on an IPv6 socket.
    return IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127;
  }
  return false;
}

std::optional<std::string> RandomHex(size_t bytes) {
  std::vector<unsigned char> random(bytes);
  if (!FillRandom(random.data(), random.size())) return std::nullopt;
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(bytes * 2);
  for (unsigned char byte : random) {
    hex.push_back(kDigits[byte >> 4]);
    hex.push_back(kDigits[byte & 15]);
  }
  return hex;
}

AccessControl::AccessControl(AccessOptions options) : options_(std::move(options)) {}

std::optional<Role> AccessControl::RoleOfToken(std::string_view token) const {
  // Both comparisons always run, so the time does not tell which role (if any) matched.
  const bool pilot = options_.pilot_token && ConstantTimeEquals(token, *options_.pilot_token);
  const bool observer =
      options_.observer_token && ConstantTimeEquals(token, *options_.observer_token);
  if (pilot) return Role::kPilot;
  if (observer) return Role::kObserver;
  return std::nullopt;
}

int AccessControl::BlockedForSeconds(std::string_view client, Clock::time_point now) const {
  const auto it = failures_.find(client);
  if (it == failures_.end() || it->second.count < options_.login_failures_allowed) return 0;
  const Clock::time_point end =
      it->second.window_start + std::chrono::seconds(options_.login_window_s);
  if (now >= end) return 0;
  const auto left_ms = std::chrono::duration_cast<std::chrono::milliseconds>(end - now).count();
  return static_cast<int>((left_ms + 999) / 1000);
}

void AccessControl::RecordFailure(std::string_view client, Clock::time_point now) {
  const auto window = std::chrono::seconds(options_.login_window_s);
  auto it = failures_.find(client);
  if (it == failures_.end()) {
    if (failures_.size() >= static_cast<size_t>(options_.max_tracked_clients)) {
      std::erase_if(failures_,
                    [&](const auto& entry) { return now - entry.second.window_start >= window; });
      if (failures_.size() >= static_cast<size_t>(options_.max_tracked_clients)) {
        // Still full of live windows: forget the oldest one (memory stays bounded).
        auto oldest =
            std::min_element(failures_.begin(), failures_.end(), [](const auto& a, const auto& b) {
              return a.second.window_start < b.second.window_start;
            });
        failures_.erase(oldest);
      }
    }
    it = failures_.emplace(std::string(client), Failures{0, now}).first;
  }
  Failures& failures = it->second;
  if (now - failures.window_start >= window) failures = Failures{0, now};
  ++failures.count;
}

HttpError AccessControl::TooManyFailures(int retry_after_s) const {
  return HttpError{429, "too_many_failed_logins",
                   "more than " + std::to_string(options_.login_failures_allowed) +
                       " failed logins from this address within " +
                       std::to_string(options_.login_window_s) + " s: try again in " +
                       std::to_string(retry_after_s) + " s"};
}

std::optional<Role> AccessControl::SessionRole(std::string_view cookie_header,
                                               Clock::time_point now) {
  const std::optional<std::string_view> id = CookieValue(cookie_header, kSessionCookieName);
  if (!id) return std::nullopt;
  const auto it = sessions_.find(*id);
  if (it == sessions_.end()) return std::nullopt;
  if (now >= it->second.expires) {
    sessions_.erase(it);
    return std::nullopt;
  }
  return it->second.role;
}

AccessDecision AccessControl::Check(const AccessRequest& request, Clock::time_point now) {
  AccessDecision decision;
  if (request.need == Need::kNothing) return decision;
  auto unauthorized = [&](std::string message) {
    decision.refusal = HttpError{401, "unauthorized", std::move(message)};
    decision.www_authenticate = true;
    return decision;
  };

  if (request.need == Need::kSession) {
    // Login and logout from a browser: only from the server's own pages. (A script without an
    // Origin header is no page and is let through.)
    if (!request.origin.empty() && !OriginAllowed(request.origin, request.host, options_))
      decision.refusal = HttpError{403, "origin_refused",
                                   "requests from another page's origin may not log in or out"};
    return decision;
  }

  const bool identify = request.need == Need::kIdentify;
  if (!request.authorization.empty()) {
    const std::optional<std::string_view> token = BearerToken(request.authorization);
    if (!token) {
      if (identify) {  // no token was tried: nobody, and nothing to count
        decision.bearer_rejected = true;
        return decision;
      }
      return unauthorized("the Authorization header must be \"Bearer <token>\"");
    }
    if (const int wait_s = BlockedForSeconds(request.client_address, now)) {
      decision.refusal = TooManyFailures(wait_s);
      decision.retry_after_s = wait_s;
      return decision;
    }
    decision.role = RoleOfToken(*token);
    if (!decision.role) {
      RecordFailure(request.client_address, now);
      if (identify) {
        decision.bearer_rejected = true;
        return decision;
      }
      return unauthorized("the bearer token is neither the pilot's nor the observer's");
    }
    failures_.erase(std::string(request.client_address));
  } else if (!request.cookie.empty()) {
    decision.role = SessionRole(request.cookie, now);
    decision.by_cookie = decision.role.has_value();
  }

  if (identify) return decision;
  if (request.need == Need::kRead || request.need == Need::kSocket) {
    if (!decision.role && !options_.open_reads)
      return unauthorized(
          "reading needs a role: send \"Authorization: Bearer <token>\" or log in "
          "with POST /api/v1/session");
    // A socket stays open: another site's page must not get one, with a cookie or without.
    const bool foreign_page =
        request.need == Need::kSocket &&
        (request.origin.empty() ? decision.by_cookie
                                : !OriginAllowed(request.origin, request.host, options_));
    if (foreign_page)
      decision.refusal =
          HttpError{403, "origin_refused",
                    "a WebSocket may only be opened from the server's own page (Origin)"};
    return decision;
  }
  // Need::kWrite
  if (!decision.role)
    return unauthorized(options_.pilot_token
                            ? "changing needs the pilot role: send \"Authorization: Bearer "
                              "<pilot token>\" or log in with POST /api/v1/session"
                            : "changing needs the pilot role, and no pilot token is configured");
  if (*decision.role != Role::kPilot) {
    decision.refusal = HttpError{403, "forbidden", "an observer may read but not change anything"};
    return decision;
  }
  if (decision.by_cookie && !OriginAllowed(request.origin, request.host, options_)) {
    decision.refusal = HttpError{
        403, "origin_refused",
        request.origin.empty()
            ? "a change authenticated by the session cookie must carry an Origin header"
            : "a change authenticated by the session cookie must come from the server's own page "
              "(Origin is another site)"};
    return decision;
  }
  return decision;
}

LoginResult AccessControl::Login(std::string_view token, std::string_view client_address,
                                 Clock::time_point now) {
  LoginResult result;
  if (const int wait_s = BlockedForSeconds(client_address, now)) {
    result.refusal = TooManyFailures(wait_s);
    result.retry_after_s = wait_s;
    return result;
  }
  const std::optional<Role> role = RoleOfToken(token);
  if (!role) {
    RecordFailure(client_address, now);
    result.refusal =
        HttpError{401, "unauthorized", "the token is neither the pilot's nor the observer's"};
    return result;
  }
  std::optional<std::string> id = RandomHex(kSessionIdBytes);
  if (!id) {
    result.refusal =
        HttpError{503, "no_randomness", "the kernel gave no random bytes for a session"};
    return result;
  }
  failures_.erase(std::string(client_address));
  std::erase_if(sessions_, [&](const auto& entry) { return now >= entry.second.expires; });
  if (sessions_.size() >= static_cast<size_t>(options_.max_sessions)) {
    auto soonest = std::min_element(
        sessions_.begin(), sessions_.end(),
        [](const auto& a, const auto& b) { return a.second.expires < b.second.expires; });
    sessions_.erase(soonest);
  }
  sessions_[*id] = Session{*role, now + std::chrono::seconds(options_.session_lifetime_s)};
  result.role = *role;
  result.session_id = std::move(*id);
  result.lifetime_s = options_.session_lifetime_s;
  return result;
}

bool AccessControl::Logout(std::string_view cookie_header) {
  const std::optional<std::string_view> id = CookieValue(cookie_header, kSessionCookieName);
  if (!id) return false;
  const auto it = sessions_.find(*id);
  if (it == sessions_.end()) return false;
  sessions_.erase(it);
  return true;
}

std::string AccessControl::SessionCookie(std::string_view session_id, int lifetime_s) {
  // No Secure attribute: the server speaks plain HTTP and the browser would never send it back.
  return std::string(kSessionCookieName) + "=" + std::string(session_id) +
         "; HttpOnly; SameSite=Strict; Path=/; Max-Age=" + std::to_string(lifetime_s);
}

std::string AccessControl::ExpiredSessionCookie() {
  return std::string(kSessionCookieName) + "=; HttpOnly; SameSite=Strict; Path=/; Max-Age=0";
}

EnvironmentLookup ProcessEnvironment() {
  return [](const char* name) -> std::optional<std::string> {
    const char* value = std::getenv(name);
    if (!value || !*value) return std::nullopt;
    return std::string(value);
  };
}

LoadedTokens LoadOrCreateTokens(const std::filesystem::path& pilot_file,
                                const std::filesystem::path& observer_file,
                                const EnvironmentLookup& environment) {
  LoadedTokens loaded;
  TokenOutcome pilot = TokenFor("pilot", "ROVDEPTH_PILOT_TOKEN", pilot_file, environment);
  if (!pilot.error.empty()) {
    loaded.error = pilot.error;
    return loaded;
  }
  TokenOutcome observer =
      TokenFor("observer", "ROVDEPTH_OBSERVER_TOKEN", observer_file, environment);
  if (!observer.error.empty()) {
    loaded.error = observer.error;
    return loaded;
  }
  AccessOptions access;
  access.pilot_token = std::move(pilot.token);
  access.observer_token = std::move(observer.token);
  if (auto why = access.Check()) {
    loaded.error = *why;
    return loaded;
  }
  if (!access.pilot_token) log::Warning("access", "no pilot token: nobody can change parameters");
  loaded.access = std::move(access);
  return loaded;
}

}  // namespace rovdepth::net
