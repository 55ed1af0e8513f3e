// The access and request-body parsers: the input is seven header values, one per line
// (Authorization, Cookie, Origin, Host, Content-Type, Content-Length, Transfer-Encoding), then
// the body. The harness runs what the lws callback runs on them: AccessControl::Check for every
// Need (with a pilot session logged in, so that a cookie can name it), Login, CheckBodyHead, the
// chunked decoder on the body in pieces and ParseJsonBody.
//
// Invariants: only the pilot's token or the pilot's session grants the pilot; a write is only
// granted to the pilot, and by cookie only with an allowed Origin; a WebSocket never to a page
// of a refused Origin; refusals are 401/403/429 and
// a 401 asks for Bearer; a parsed bearer token or cookie value is a part of its header with no
// separator in it; body refusals are 400/413/415 and an accepted Content-Length is a number
// within the limit; a decoded body never exceeds the limit; a JSON refusal is 400 with its byte
// inside the body.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.h"
#include "net/access.h"
#include "net/request_body.h"

namespace {

using namespace rovdepth::net;

constexpr const char* kPilot = "pilot-token-0123456789abcdef";
constexpr const char* kObserver = "observer-token-0123456789abcdef";

bool Contains(std::string_view haystack, std::string_view needle) {
  return haystack.find(needle) != std::string_view::npos;
}

void CheckAccess(AccessControl& access, const std::string& session_cookie,
                 const std::vector<std::string_view>& fields, bool use_session) {
  const std::string cookie =
      use_session ? std::string(fields[1]) + "; " + session_cookie : std::string(fields[1]);
  const std::optional<std::string_view> bearer = BearerToken(fields[0]);
  if (bearer) {
    FUZZ_CHECK(Contains(fields[0], *bearer), "bearer token is not part of its header");
    FUZZ_CHECK(!bearer->empty() && !Contains(*bearer, " ") && !Contains(*bearer, ","),
               "bearer token with a separator");
  }
  if (const auto value = CookieValue(cookie, kSessionCookieName))
    FUZZ_CHECK(!Contains(*value, ";"), "cookie value with ';'");
  const bool origin_allowed = OriginAllowed(fields[2], fields[3], access.options());
  FUZZ_CHECK(OriginAllowed(fields[2], fields[3], access.options()) == origin_allowed,
             "OriginAllowed is not deterministic");

  for (Need need : {Need::kNothing, Need::kRead, Need::kWrite, Need::kSession, Need::kSocket}) {
    AccessRequest request;
    request.need = need;
    request.authorization = fields[0];
    request.cookie = cookie;
    request.origin = fields[2];
    request.host = fields[3];
    request.client_address = "10.0.0.1";
    const AccessDecision decision = access.Check(request, AccessControl::Clock::now());
    if (decision.refusal) {
      const int status = decision.refusal->status;
      FUZZ_CHECK(status == 401 || status == 403 || status == 429, "refusal status %d", status);
      FUZZ_CHECK(status != 401 || decision.www_authenticate, "401 without WWW-Authenticate");
      FUZZ_CHECK(status != 429 || decision.retry_after_s > 0, "429 without Retry-After");
      FUZZ_CHECK(!Contains(decision.refusal->message, kPilot), "the token in a message");
      continue;
    }
    if (need == Need::kNothing || need == Need::kSession) continue;
    if (decision.role == Role::kPilot) {
      const bool by_token = bearer && *bearer == kPilot;
      FUZZ_CHECK(by_token || (use_session && decision.by_cookie), "pilot without its credential");
    }
    if (need == Need::kSocket)
      FUZZ_CHECK(fields[2].empty() ? !decision.by_cookie : origin_allowed,
                 "a socket granted to another page");
    if (need == Need::kWrite) {
      FUZZ_CHECK(decision.role == Role::kPilot, "a write granted to a non-pilot");
      FUZZ_CHECK(!decision.by_cookie || origin_allowed, "a cookie write from a refused Origin");
    }
  }
}

void CheckBody(const std::vector<std::string_view>& fields, std::string_view body) {
  constexpr size_t kLimit = 256;  // small, so that the fuzzer reaches it
  if (const auto refusal =
          CheckBodyHead(fields[4], fields[5], fields[6], "application/json", kLimit)) {
    const int status = refusal->status;
    FUZZ_CHECK(status == 400 || status == 413 || status == 415, "body refusal %d", status);
  } else {
    FUZZ_CHECK(MediaTypeIs(fields[4], "application/json"), "accepted another media type");
    if (!fields[5].empty()) {
      FUZZ_CHECK(fields[5].find_first_not_of("0123456789") == std::string_view::npos,
                 "accepted a Content-Length that is not a number");
      // Leading zeros are allowed (RFC 9110: 1*DIGIT): "0000" is 0.
      const size_t first_digit = std::min(fields[5].find_first_not_of('0'), fields[5].size());
      const std::string_view digits = fields[5].substr(first_digit);
      FUZZ_CHECK(digits.size() <= 3 && (digits.empty() || std::stoul(std::string(digits)) <= kLimit),
                 "accepted a Content-Length over the limit");
    }
  }

  // The body as a chunked framing, fed in pieces of a size taken from its first byte.
  ChunkedBodyDecoder decoder(kLimit);
  std::string decoded;
  const size_t piece = body.empty() ? 1 : 1 + static_cast<unsigned char>(body[0]) % 17;
  ChunkedBodyDecoder::Result result = ChunkedBodyDecoder::Result::kMore;
  for (size_t i = 0; i < body.size() && result == ChunkedBodyDecoder::Result::kMore; i += piece)
    result = decoder.Feed(body.substr(i, piece), decoded);
  FUZZ_CHECK(decoded.size() <= kLimit, "decoded %zu bytes past the limit", decoded.size());
  FUZZ_CHECK(result != ChunkedBodyDecoder::Result::kMalformed || !decoder.error().empty(),
             "malformed without a reason");

  const auto parsed = ParseJsonBody(body);
  if (const auto* error = std::get_if<JsonBodyError>(&parsed)) {
    FUZZ_CHECK(error->error.status == 400, "JSON refusal %d", error->error.status);
    FUZZ_CHECK(!error->at_byte || *error->at_byte <= body.size(), "at_byte past the body");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view input(reinterpret_cast<const char*>(data), size);
  std::vector<std::string_view> fields;
  while (fields.size() < 7) {
    const size_t end = std::min(input.find('\n'), input.size());
    fields.push_back(input.substr(0, end));
    input.remove_prefix(std::min(end + 1, input.size()));
  }
  const std::string_view body = input;

  AccessOptions options;
  options.pilot_token = kPilot;
  options.observer_token = kObserver;
  options.open_reads = !fields[3].empty() && fields[3].front() == '1';
  options.allowed_origins = {"http://dashboard.local:3000"};
  options.login_failures_allowed = 3;
  AccessControl access(options);
  const LoginResult login = access.Login(kPilot, "10.0.0.2", AccessControl::Clock::now());
  FUZZ_CHECK(!login.refusal, "the pilot's login was refused");
  const std::string session_cookie = std::string(kSessionCookieName) + "=" + login.session_id;

  CheckAccess(access, session_cookie, fields, false);
  CheckAccess(access, session_cookie, fields, true);
  // A login with whatever the body is: only the two tokens pass.
  const LoginResult attempt = access.Login(body, "10.0.0.3", AccessControl::Clock::now());
  FUZZ_CHECK(attempt.refusal.has_value() == (body != kPilot && body != kObserver),
             "a login decided wrongly");
  CheckBody(fields, body);
  return 0;
}
