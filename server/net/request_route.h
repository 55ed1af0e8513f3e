#pragma once
// The per-request decision of the HTTP server, free of lws so that it can be tested and fuzzed
// on its own: URL length, route lookup (kRoutes, first match wins), method check, what access
// the request needs (access.h) and whether and as what its body is read.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include "net/access.h"
#include "net/static_files.h"

namespace rovdepth::net {

enum class Method { kGet, kHead, kPost, kPut, kPatch, kDelete, kOptions, kOther };

// "GET", "HEAD", ...; "?" for kOther.
std::string_view MethodName(Method method);

// What answers a routed request (a handler of HttpServer).
enum class RouteHandler {
  kStatus,
  kOverlaySnapshot,
  kDistanceSnapshot,
  kCloudPlySnapshot,
  kOverlayStream,
  kLeftStream,
  kRightStream,
  kDistanceStream,
  kSharedFile,
  kWebFile,
  kParams,             // GET, PATCH /api/v1/params
  kParamsSchema,       // GET /api/v1/params/schema
  kParamsHistory,      // GET /api/v1/params/history
  kPresets,            // GET /api/v1/presets
  kPreset,             // GET, PUT, DELETE /api/v1/presets/{name}
  kPresetApply,        // POST /api/v1/presets/{name}/apply
  kSession,            // GET, POST, DELETE /api/v1/session
  kOpenApi,            // GET /api/v1/openapi.json (shared/openapi.json)
  kLayouts,            // GET /api/v1/layouts
  kLayout,             // GET, PUT, DELETE /api/v1/layouts/{name}
  kRecording,          // GET, POST /api/v1/recording
  kCalibration,        // GET /api/v1/calibration
  kCalibrationAction,  // POST /api/v1/calibration/{action}
};

// Whether a query fragment ("name=value" as lws splits the query at '&') carries a credential:
// its name is token, access_token or session (any case). Such requests are refused: a URL ends
// up in logs, proxies and browser history.
bool IsCredentialQueryParameter(std::string_view fragment);

// Preset and layout names: 1-64 characters of [A-Za-z0-9._-] (anything else is no such preset
// or layout: 404).
bool IsPresetName(std::string_view name);

// What the server knows of a request when lws hands it over.
struct RequestHead {
  Method method = Method::kOther;
  std::string_view path;         // percent-decoded by lws, without the query
  size_t query_bytes = 0;        // length of the query string as lws stores it
  bool has_body_header = false;  // Content-Length or Transfer-Encoding present
  bool token_in_query = false;   // the query has a "token" parameter (credentials in a URL)
};

struct RouteDecision {
  bool is_api = false;             // an /api/ path
  bool close_after = false;        // it may carry a body that is not read: close after the answer
  std::optional<HttpError> error;  // 400 (token in the URL), 404, 405 or 414; else `handler`
  std::string allow;               // the Allow header of a 405
  RouteHandler handler = RouteHandler::kWebFile;
  std::string_view rest;       // the path after a prefix route's prefix (a view into head.path)
  std::string_view name;       // the {name} of a preset or layout route (a view into head.path)
  Need need = Need::kNothing;  // what access.h must grant first
  std::string_view body_type;  // non-empty: the body is read, and must be of this type
};

RouteDecision DecideRoute(const RequestHead& head, size_t max_url_bytes);

}  // namespace rovdepth::net
