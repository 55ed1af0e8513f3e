#include "net/request_route.h"

#include <algorithm>

namespace rovdepth::net {
namespace {

constexpr unsigned Bit(Method method) { return 1u << static_cast<unsigned>(method); }
constexpr unsigned kGetOrHead = Bit(Method::kGet) | Bit(Method::kHead);

constexpr Method kNamedMethods[] = {Method::kGet,   Method::kHead,   Method::kPost,   Method::kPut,
                                    Method::kPatch, Method::kDelete, Method::kOptions};

std::string AllowHeader(unsigned methods) {
  std::string allow;
  for (Method method : kNamedMethods) {
    if (!(methods & Bit(method))) continue;
    if (!allow.empty()) allow += ", ";
    allow += MethodName(method);
  }
  return allow;
}

constexpr unsigned kWrites =
    Bit(Method::kPost) | Bit(Method::kPut) | Bit(Method::kPatch) | Bit(Method::kDelete);

// {name}: one path segment (checked by IsPresetName after the match).
enum class Match { kExact, kPrefix, kNameSegment, kNameSegmentThenSuffix };
// Who may use a route: nobody needs anything; data routes need a role to read and the pilot for
// any other method; the session route tells who is asking (GET), logs in (POST) and out.
enum class Guard { kPublic, kData, kSession };
struct Route {
  std::string_view path = {};  // for kNameSegment*: the part before {name}
  Match match = Match::kExact;
  unsigned methods = 0;  // 0 without a handler: the prefix has no such route (404)
  std::optional<RouteHandler> handler = std::nullopt;
  Guard guard = Guard::kPublic;
  unsigned body_methods = 0;        // the methods whose body is read ...
  std::string_view body_type = {};  // ... as this media type
  std::string_view suffix = {};     // kNameSegmentThenSuffix: what follows {name}
  std::string_view noun = {};       // kNameSegment*: what {name} names, for the 404
};
constexpr std::string_view kJson = "application/json";
constexpr std::string_view kMergePatch = "application/merge-patch+json";
// Every URL path the server answers, first match wins.
constexpr Route kRoutes[] = {
    {.path = "/api/v1/status",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kStatus,
     .guard = Guard::kData},
    {.path = "/api/v1/snapshot/overlay.jpg",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kOverlaySnapshot,
     .guard = Guard::kData},
    {.path = "/api/v1/snapshot/distance.png",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kDistanceSnapshot,
     .guard = Guard::kData},
    {.path = "/api/v1/snapshot/cloud.ply",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kCloudPlySnapshot,
     .guard = Guard::kData},
    {.path = "/api/v1/params",
     .match = Match::kExact,
     .methods = kGetOrHead | Bit(Method::kPatch),
     .handler = RouteHandler::kParams,
     .guard = Guard::kData,
     .body_methods = Bit(Method::kPatch),
     .body_type = kMergePatch},
    {.path = "/api/v1/params/schema",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kParamsSchema,
     .guard = Guard::kData},
    {.path = "/api/v1/params/history",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kParamsHistory,
     .guard = Guard::kData},
    {.path = "/api/v1/presets",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kPresets,
     .guard = Guard::kData},
    {.path = "/api/v1/presets/",
     .match = Match::kNameSegment,
     .methods = kGetOrHead | Bit(Method::kPut) | Bit(Method::kDelete),
     .handler = RouteHandler::kPreset,
     .guard = Guard::kData,
     .body_methods = Bit(Method::kPut),
     .body_type = kJson,
     .noun = "preset"},
    {.path = "/api/v1/presets/",
     .match = Match::kNameSegmentThenSuffix,
     .methods = Bit(Method::kPost),
     .handler = RouteHandler::kPresetApply,
     .guard = Guard::kData,
     .suffix = "/apply",
     .noun = "preset"},
    {.path = "/api/v1/layouts",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kLayouts,
     .guard = Guard::kData},
    {.path = "/api/v1/layouts/",
     .match = Match::kNameSegment,
     .methods = kGetOrHead | Bit(Method::kPut) | Bit(Method::kDelete),
     .handler = RouteHandler::kLayout,
     .guard = Guard::kData,
     .body_methods = Bit(Method::kPut),
     .body_type = kJson,
     .noun = "layout"},
    {.path = "/api/v1/recording",
     .match = Match::kExact,
     .methods = kGetOrHead | Bit(Method::kPost),
     .handler = RouteHandler::kRecording,
     .guard = Guard::kData,
     .body_methods = Bit(Method::kPost),
     .body_type = kJson},
    {.path = "/api/v1/calibration",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kCalibration,
     .guard = Guard::kData},
    {.path = "/api/v1/calibration/",
     .match = Match::kNameSegment,
     .methods = Bit(Method::kPost),
     .handler = RouteHandler::kCalibrationAction,
     .guard = Guard::kData,
     .body_methods = Bit(Method::kPost),
     .body_type = kJson,
     .noun = "calibration action"},
    {.path = "/api/v1/session",
     .match = Match::kExact,
     .methods = kGetOrHead | Bit(Method::kPost) | Bit(Method::kDelete),
     .handler = RouteHandler::kSession,
     .guard = Guard::kSession,
     .body_methods = Bit(Method::kPost),
     .body_type = kJson},
    // The description of every route: documentation, readable by anyone.
    {.path = "/api/v1/openapi.json",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kOpenApi},
    {.path = "/stream/overlay.mjpg",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kOverlayStream,
     .guard = Guard::kData},
    {.path = "/stream/left.mjpg",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kLeftStream,
     .guard = Guard::kData},
    {.path = "/stream/right.mjpg",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kRightStream,
     .guard = Guard::kData},
    {.path = "/stream/distance.mjpg",
     .match = Match::kExact,
     .methods = kGetOrHead,
     .handler = RouteHandler::kDistanceStream,
     .guard = Guard::kData},
    // Other API and stream paths are unknown routes, never file look-ups.
    {.path = "/api/", .match = Match::kPrefix, .methods = 0},
    {.path = "/stream/", .match = Match::kPrefix, .methods = 0},
    // WebSockets (/ws/v1/cloud, /ws/v1/telemetry) are upgrades, taken before this table.
    {.path = "/ws/", .match = Match::kPrefix, .methods = 0},
    {.path = "/shared/",
     .match = Match::kPrefix,
     .methods = kGetOrHead,
     .handler = RouteHandler::kSharedFile},
    {.path = "/",
     .match = Match::kPrefix,
     .methods = kGetOrHead,
     .handler = RouteHandler::kWebFile},
};

// The {name} segment of `path` for `route`, or nullopt when the route does not match.
std::optional<std::string_view> NameSegment(const Route& route, std::string_view path) {
  if (!path.starts_with(route.path)) return std::nullopt;
  std::string_view rest = path.substr(route.path.size());
  if (route.match == Match::kNameSegmentThenSuffix) {
    if (!rest.ends_with(route.suffix)) return std::nullopt;
    rest.remove_suffix(route.suffix.size());
  }
  if (rest.empty() || rest.find('/') != std::string_view::npos) return std::nullopt;
  return rest;
}

const Route* FindRoute(std::string_view path, std::string_view& name) {
  for (const Route& route : kRoutes) {
    switch (route.match) {
      case Match::kExact:
        if (path == route.path) return &route;
        break;
      case Match::kPrefix:
        if (path.starts_with(route.path)) return &route;
        break;
      case Match::kNameSegment:
      case Match::kNameSegmentThenSuffix:
        if (auto segment = NameSegment(route, path)) {
          name = *segment;
          return &route;
        }
        break;
    }
  }
  return nullptr;
}

}  // namespace

std::string_view MethodName(Method method) {
  switch (method) {
    case Method::kGet:
      return "GET";
    case Method::kHead:
      return "HEAD";
    case Method::kPost:
      return "POST";
    case Method::kPut:
      return "PUT";
    case Method::kPatch:
      return "PATCH";
    case Method::kDelete:
      return "DELETE";
    case Method::kOptions:
      return "OPTIONS";
    case Method::kOther:
      break;
  }
  return "?";
}

bool IsCredentialQueryParameter(std::string_view fragment) {
  const std::string_view name = fragment.substr(0, std::min(fragment.find('='), fragment.size()));
  for (std::string_view credential : {"token", "access_token", "session"}) {
    if (name.size() != credential.size()) continue;
    bool same = true;
    for (size_t i = 0; i < name.size(); ++i) {
      char c = name[i];
      if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
      same = same && c == credential[i];
    }
    if (same) return true;
  }
  return false;
}

bool IsPresetName(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name) {
    const bool allowed = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') ||
                         (c >= '0' && c <= '9') || c == '.' || c == '_' || c == '-';
    if (!allowed) return false;
  }
  return true;
}

RouteDecision DecideRoute(const RequestHead& head, size_t max_url_bytes) {
  RouteDecision decision;
  const Method method = head.method;
  std::string_view path = head.path;
  // A body that is not read would be parsed as the next request: close after answering.
  decision.close_after = method == Method::kPost || method == Method::kPut ||
                         method == Method::kPatch || head.has_body_header;
  decision.is_api = path.starts_with("/api/");
  const std::string shown_path(path.substr(0, 200));
  const size_t url_bytes = path.size() + head.query_bytes;
  if (url_bytes > max_url_bytes) {
    decision.error = HttpError{414, "uri_too_long",
                               "request URL has " + std::to_string(url_bytes) +
                                   " bytes, the limit is " + std::to_string(max_url_bytes)};
    return decision;
  }
  if (head.token_in_query) {
    decision.error = HttpError{400, "token_in_url",
                               "credentials never go in a URL (it ends up in logs and browser "
                               "history): send \"Authorization: Bearer <token>\" or log in with "
                               "POST /api/v1/session"};
    return decision;
  }
  std::string_view name;
  const Route* route = FindRoute(path, name);
  if (!route || !route->handler) {
    decision.error = HttpError{404, "not_found",
                               "no route " + std::string(MethodName(method)) + " " + shown_path};
    return decision;
  }
  if (!(route->methods & Bit(method))) {
    decision.allow = AllowHeader(route->methods);
    decision.error = HttpError{405, "method_not_allowed",
                               std::string(MethodName(method)) + " is not allowed on " +
                                   shown_path + " (allowed: " + decision.allow + ")"};
    return decision;
  }
  if ((route->match == Match::kNameSegment || route->match == Match::kNameSegmentThenSuffix) &&
      !IsPresetName(name)) {
    const std::string noun(route->noun);
    decision.error = HttpError{404, "not_found",
                               "no " + noun + " \"" + std::string(name.substr(0, 80)) + "\": a " +
                                   noun + " name has 1-64 characters of A-Z a-z 0-9 . _ -"};
    return decision;
  }
  decision.handler = *route->handler;
  decision.name = name;
  switch (route->guard) {
    case Guard::kPublic:
      decision.need = Need::kNothing;
      break;
    case Guard::kData:
      decision.need = (Bit(method) & kWrites) ? Need::kWrite : Need::kRead;
      break;
    case Guard::kSession:
      // Reading the session tells who the credentials are; it needs none.
      decision.need =
          (method == Method::kGet || method == Method::kHead) ? Need::kIdentify : Need::kSession;
      break;
  }
  if (route->body_methods & Bit(method)) {
    decision.body_type = route->body_type;
    // The body is read, so the connection can serve the next request (unless a refusal comes
    // before the body is read: the server closes then).
    decision.close_after = false;
  }
  decision.rest =
      route->match == Match::kPrefix ? path.substr(route->path.size()) : std::string_view();
  return decision;
}

}  // namespace rovdepth::net
