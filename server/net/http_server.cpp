#include "net/http_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <map>
#include <mutex>
#include <span>
#include <sstream>
#include <string_view>
#include <tuple>
#include <utility>
#include <vector>

#include <libwebsockets.h>

#include "base/log.h"
#include "net/http_format.h"
#include "net/request_body.h"
#include "net/request_route.h"
#include "net/static_files.h"
#include "net/stream_query.h"
#include "net/websocket_hub.h"

namespace rovdepth::net {
namespace {

// lws's own warnings and errors, in the server's log.
void EmitLwsLog(int level, const char* line) {
  log::Write(level == LLL_ERR ? log::Level::kError : log::Level::kWarning, "lws", line);
}

struct MethodToken {
  lws_token_indexes token;
  Method method;
};
constexpr MethodToken kMethods[] = {
    {WSI_TOKEN_GET_URI, Method::kGet},         {WSI_TOKEN_HEAD_URI, Method::kHead},
    {WSI_TOKEN_POST_URI, Method::kPost},       {WSI_TOKEN_PUT_URI, Method::kPut},
    {WSI_TOKEN_PATCH_URI, Method::kPatch},     {WSI_TOKEN_DELETE_URI, Method::kDelete},
    {WSI_TOKEN_OPTIONS_URI, Method::kOptions},
};

Method MethodOf(lws* wsi) {
  for (const MethodToken& entry : kMethods)
    if (lws_hdr_total_length(wsi, entry.token) > 0) return entry.method;
  return Method::kOther;
}

// A request header's value as lws stored it; empty when absent.
std::string HeaderValue(lws* wsi, lws_token_indexes token) {
  const int length = lws_hdr_total_length(wsi, token);
  if (length <= 0) return {};
  std::string value(static_cast<size_t>(length) + 1, '\0');
  const int copied = lws_hdr_copy(wsi, value.data(), length + 1, token);
  value.resize(copied > 0 ? static_cast<size_t>(copied) : 0);
  return value;
}

bool IsParameterRoute(RouteHandler handler) {
  switch (handler) {
    case RouteHandler::kParams:
    case RouteHandler::kParamsSchema:
    case RouteHandler::kParamsHistory:
    case RouteHandler::kPresets:
    case RouteHandler::kPreset:
    case RouteHandler::kPresetApply:
      return true;
    default:
      return false;
  }
}

// Whether one of the query's "name=value" fragments is a credential (see DecideRoute).
bool QueryHasToken(lws* wsi, size_t query_bytes) {
  if (query_bytes == 0) return false;
  std::string fragment(query_bytes + 1, '\0');
  for (int index = 0;; ++index) {
    const int n = lws_hdr_copy_fragment(wsi, fragment.data(), static_cast<int>(fragment.size()),
                                        WSI_TOKEN_HTTP_URI_ARGS, index);
    if (n < 0) return false;
    if (IsCredentialQueryParameter(std::string_view(fragment.data(), static_cast<size_t>(n))))
      return true;
  }
}

// The address to bind, parsed once; `any` means the wildcard address of its family.
struct BindAddress {
  int family = AF_INET;
  sockaddr_storage storage{};
  socklen_t length = 0;
  bool any = false;
};

std::optional<BindAddress> ParseBindAddress(const std::string& text, int port) {
  BindAddress address;
  auto* v4 = reinterpret_cast<sockaddr_in*>(&address.storage);
  auto* v6 = reinterpret_cast<sockaddr_in6*>(&address.storage);
  if (inet_pton(AF_INET, text.c_str(), &v4->sin_addr) == 1) {
    v4->sin_family = AF_INET;
    v4->sin_port = htons(static_cast<uint16_t>(port));
    address.length = sizeof(sockaddr_in);
    address.any = v4->sin_addr.s_addr == htonl(INADDR_ANY);
    return address;
  }
  if (inet_pton(AF_INET6, text.c_str(), &v6->sin6_addr) == 1) {
    address.family = v6->sin6_family = AF_INET6;
    v6->sin6_port = htons(static_cast<uint16_t>(port));
    address.length = sizeof(sockaddr_in6);
    address.any = IN6_IS_ADDR_UNSPECIFIED(&v6->sin6_addr);
    return address;
  }
  return std::nullopt;
}

std::string HostPort(const std::string& address, int port) {
  const bool v6 = address.find(':') != std::string::npos;
  return (v6 ? "[" + address + "]" : address) + ":" + std::to_string(port);
}

// lws reports a taken port only as "init server failed" on stderr, so the same bind is tried
// first here (SO_REUSEADDR like lws) to give the caller a reason.
std::optional<std::string> ProbeBind(const BindAddress& address, const std::string& text,
                                     int port) {
  const int fd = ::socket(address.family, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return "cannot create a socket: " + std::string(std::strerror(errno));
  const int one = 1;
  ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  const int result =
      ::bind(fd, reinterpret_cast<const sockaddr*>(&address.storage), address.length);
  const int error = errno;
  ::close(fd);
  if (result == 0) return std::nullopt;
  std::string why = "cannot listen on " + HostPort(text, port) + ": " + std::strerror(error);
  if (error == EADDRINUSE)
    why += " (another program listens there; choose another port, or 0 for any free port)";
  else if (error == EADDRNOTAVAIL)
    why += " (bind_address is not an address of this machine)";
  return why;
}

// The context pointer that the backend's wake function reaches; shared so that the function
// stays harmless after the server is destroyed.
struct WakeTarget {
  std::mutex mutex;
  lws_context* context = nullptr;
  void Wake() {
    std::lock_guard lock(mutex);
    if (context) lws_cancel_service(context);
  }
};

// A view of bytes a response body is gathered from.
struct Segment {
  const unsigned char* data;
  size_t size;
};

// Copies up to `capacity` bytes of the concatenated segments, starting at `offset`.
size_t Gather(std::span<const Segment> segments, size_t offset, unsigned char* out,
              size_t capacity) {
  size_t written = 0;
  for (const Segment& segment : segments) {
    if (offset >= segment.size) {
      offset -= segment.size;
      continue;
    }
    const size_t n = std::min(segment.size - offset, capacity - written);
    std::memcpy(out + written, segment.data + offset, n);
    written += n;
    offset = 0;
    if (written == capacity) break;
  }
  return written;
}

const unsigned char kCrLf[] = {'\r', '\n'};

// How often a stream or a waiting snapshot looks for its client having closed [us].
constexpr lws_usec_t kPeerCheckPeriodUs = 100 * 1000;

// What a client whose response is still open has done to its socket. lws 4.1 does not read
// while a response is open, so it would notice a close only when a write fails; meanwhile poll
// reports the socket readable at once each time (a busy loop until then).
enum class PeerState { kQuiet, kSentData, kClosed };
PeerState PeekPeer(lws* wsi) {
  char byte;
  const ssize_t n = ::recv(lws_get_socket_fd(wsi), &byte, 1, MSG_PEEK | MSG_DONTWAIT);
  if (n > 0) return PeerState::kSentData;
  if (n == 0 || (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR))
    return PeerState::kClosed;
  return PeerState::kQuiet;
}

// One HTTP connection, kept across its keep-alive transactions.
struct Session {
  Session(lws* connection, size_t chunk_bytes) : wsi(connection), buffer(LWS_PRE + chunk_bytes) {}
  ~Session() { CloseFile(); }

  enum class State {
    kIdle,
    kReadingBody,
    kWaitingForFrame,
    kSendingHeaders,
    kSendingBody,
    kStreaming
  };
  enum class Body { kNone, kText, kImage, kFile, kStream };

  void BeginRequest(Method request_method) {
    method = request_method;
    close_after = false;
    is_api = false;
    need = Need::kNothing;
    handler = RouteHandler::kWebFile;
    name.clear();
    role.reset();
    role_by_cookie = false;
    cookie.clear();
    client_address.clear();
    request_body.clear();
    chunked.reset();
    state = State::kIdle;
    status = 200;
    content_type.clear();
    content_length = 0;
    headers.clear();
    body = Body::kNone;
    text.clear();
    image.reset();
    CloseFile();
    body_sent = 0;
  }
  void CloseFile() {
    if (file_fd >= 0) ::close(file_fd);
    file_fd = -1;
  }
  void AddHeader(const char* name, std::string value) {
    headers.emplace_back(name, std::move(value));
  }
  unsigned char* start() { return buffer.data() + LWS_PRE; }
  size_t chunk_capacity() const { return buffer.size() - LWS_PRE; }

  lws* wsi;
  std::vector<unsigned char> buffer;  // LWS_PRE + one chunk, allocated once per connection

  // The request being answered.
  Method method = Method::kOther;
  bool close_after = false;  // it may carry a body that is not read: close after the answer
  bool is_api = false;
  Need need = Need::kNothing;
  RouteHandler handler = RouteHandler::kWebFile;
  std::string name;             // a preset route's {name}
  std::optional<Role> role;     // granted by the access check
  bool role_by_cookie = false;  // ... from the session cookie (else the bearer token)
  std::string cookie;           // the Cookie header (for logout)
  std::string client_address;   // the peer's IP address (for the login limit)
  std::string request_body;     // kReadingBody: the bytes so far (at most kMaxRequestBodyBytes)
  std::optional<ChunkedBodyDecoder> chunked;  // kReadingBody of a chunked body

  // The response.
  State state = State::kIdle;
  int status = 200;
  std::string content_type;
  int64_t content_length = 0;  // -1: none (the MJPEG stream ends with the connection)
  std::vector<std::pair<const char*, std::string>> headers;  // names end in ':' as lws wants
  Body body = Body::kNone;
  std::string text;                           // kText
  std::shared_ptr<const EncodedImage> image;  // kImage, and the part being sent for kStream
  int file_fd = -1;                           // kFile
  uint64_t body_sent = 0;

  // MJPEG: which product (nullopt: the plain overlay stream), the viewer's own rate limit, the
  // part in flight and the last frame sent.
  std::optional<ProductKey> stream_product;
  std::optional<double> stream_fps;
  lws_usec_t last_part_us = 0;
  bool part_in_progress = false;
  char part_header[kMjpegPartHeaderBytes] = {};
  size_t part_header_size = 0;
  size_t part_offset = 0;
  bool sent_any_part = false;
  uint64_t last_sent_sequence = 0;

  // Snapshot waiting for a frame newer than the one current at the request.
  SnapshotKind snapshot_kind = SnapshotKind::kOverlay;
  bool snapshot_had_image = false;
  uint64_t snapshot_after_sequence = 0;
  lws_usec_t snapshot_deadline_us = 0;  // on lws_now_usecs()
};

// What lws allocates (zeroed) per connection: an HTTP session or a WebSocket client.
struct PerSessionData {
  Session* session;
  WebSocketHub::Client* websocket;
};

const char* ContentTypeOf(SnapshotKind kind) {
  switch (kind) {
    case SnapshotKind::kOverlay:
      return "image/jpeg";
    case SnapshotKind::kDistance:
      return "image/png";
    case SnapshotKind::kCloudPly:
      return "application/octet-stream";
  }
  return "application/octet-stream";
}

const char* NameOf(SnapshotKind kind) {
  switch (kind) {
    case SnapshotKind::kOverlay:
      return "overlay";
    case SnapshotKind::kDistance:
      return "distance";
    case SnapshotKind::kCloudPly:
      return "cloud";
  }
  return "?";
}

}  // namespace

class HttpServer::Impl {
 public:
  Impl(const ServerOptions& options, Backend& backend, ParameterApi* parameters, LayoutApi* layouts,
       RecordingApi* recordings, CalibrationApi* calibration)
      : options_(options),
        backend_(backend),
        parameters_(parameters),
        layouts_(layouts),
        recordings_(recordings),
        calibration_(calibration),
        access_(options.access),
        wake_target_(std::make_shared<WakeTarget>()),
        websockets_(backend, WebSocketOptions{static_cast<size_t>(options.write_chunk_bytes),
                                              options.stream_unsent_limit_bytes}) {}

  ~Impl() {
    {
      std::lock_guard lock(wake_target_->mutex);
      wake_target_->context = nullptr;
    }
    // Closing the connections calls OnClosed for each: sessions are freed, viewers drop to 0.
    if (context_) lws_context_destroy(context_);
  }

  std::optional<std::string> Start();
  int port() const { return port_; }
  void Run() {
    if (!context_) return;
    while (!stop_requested_.load()) {
      if (lws_service(context_, 0) < 0) break;
    }
  }
  void RequestStop() {
    stop_requested_.store(true);
    wake_target_->Wake();
  }

  static int Callback(lws* wsi, lws_callback_reasons reason, void* user, void* in, size_t len);

 private:
  // lws callbacks.
  int OnRequest(lws* wsi, PerSessionData* data, std::string_view path);
  int OnWritable(Session& session);
  int OnTimer(Session& session);
  void OnSnapshotTimeout(Session& session);
  int OnBody(Session& session, std::string_view bytes);
  void OnBodyComplete(Session& session);
  void OnWake();
  void OnClosed(PerSessionData* data);

  // Route handlers.
  void ServeStatus(Session& session, std::string_view rest);
  void ServeOverlaySnapshot(Session& session, std::string_view) {
    ServeSnapshot(session, SnapshotKind::kOverlay);
  }
  void ServeDistanceSnapshot(Session& session, std::string_view) {
    ServeSnapshot(session, SnapshotKind::kDistance);
  }
  void ServeStream(Session& session, ProductKind kind);
  // The one place where a WebSocket upgrade is accepted or refused (before the handshake is
  // answered): the path must be a WebSocket endpoint. The access check (role from the session
  // cookie, Origin) belongs here too.
  bool AcceptWebSocket(lws* wsi, PerSessionData* data);
  // Answers a WebSocket upgrade that access refused with the error envelope (it is still HTTP).
  void RefuseUpgrade(lws* wsi, const HttpError& refusal, int retry_after_s);
  void ServeWebFile(Session& session, std::string_view rest) {
    ServeFile(session, web_root_, rest);
  }
  void ServeSharedFile(Session& session, std::string_view rest) {
    ServeFile(session, shared_root_, rest);
  }

  void Dispatch(Session& session, std::string_view rest, const nlohmann::json* body);
  void ServeParameterRoute(Session& session, const nlohmann::json* body);
  void ServeLayoutRoute(Session& session, const nlohmann::json* body);
  void ServeRecordingRoute(Session& session, const nlohmann::json* body);
  void ServeCalibrationRoute(Session& session, const nlohmann::json* body);
  void ServeSession(Session& session, const nlohmann::json* body);

  // Responses.
  void RespondJson(Session& session, int status, const nlohmann::json& document);
  void RespondAnswer(Session& session, const ApiAnswer& answer);
  void ServeSnapshot(Session& session, SnapshotKind kind);
  void ServeFile(Session& session, const std::filesystem::path& root, std::string_view rest);
  void RespondImage(Session& session, SnapshotKind kind, std::shared_ptr<const EncodedImage> image);
  void RespondError(Session& session, int status, std::string_view code, std::string_view message);
  void BeginResponse(Session& session);
  int WriteHeaders(Session& session);
  int WriteBody(Session& session);
  int WriteStream(Session& session);
  void StartStreaming(Session& session);
  bool BeginPart(Session& session);
  int FinishTransaction(Session& session);

  std::shared_ptr<const EncodedImage> LatestOf(SnapshotKind kind) {
    switch (kind) {
      case SnapshotKind::kOverlay:
        return backend_.LatestOverlayJpeg();
      case SnapshotKind::kDistance:
        return backend_.LatestDistancePng();
      case SnapshotKind::kCloudPly:
        return backend_.LatestCloudPly();
    }
    return nullptr;
  }
  std::shared_ptr<const EncodedImage> LatestOfStream(const Session& session) {
    return session.stream_product ? backend_.LatestProduct(*session.stream_product)
                                  : backend_.LatestOverlayJpeg();
  }
  void CountStreamViewers();
  void RemoveStream(Session* session);
  void RemoveWaiter(Session* session);

  const ServerOptions options_;
  Backend& backend_;
  ParameterApi* const parameters_;     // may be nullptr
  LayoutApi* const layouts_;           // may be nullptr
  RecordingApi* const recordings_;     // may be nullptr
  CalibrationApi* const calibration_;  // may be nullptr
  AccessControl access_;
  std::shared_ptr<WakeTarget> wake_target_;
  std::atomic<bool> stop_requested_{false};
  lws_protocols protocols_[2] = {};
  lws_context* context_ = nullptr;
  lws_vhost* vhost_ = nullptr;
  int port_ = 0;
  std::filesystem::path web_root_, shared_root_;     // canonical, or empty
  std::vector<Session*> streams_;                    // MJPEG viewers
  int overlay_viewers_ = 0;                          // of the plain overlay stream
  std::map<ProductKey, int> stream_product_counts_;  // of the viewers of a product variant
  WebSocketHub websockets_;
  std::vector<Session*> snapshot_waiters_;
  log::Throttle error_log_{std::chrono::seconds(5)};  // a failing request, however often
  log::Throttle login_log_{std::chrono::seconds(5)};  // failed logins, however many
};

std::optional<std::string> HttpServer::Impl::Start() {
  if (context_) return "HttpServer::Start was already called";
  if (auto why = options_.Check()) return why;
  for (auto [root, canonical, field] :
       {std::tuple{&options_.web_root, &web_root_, "web_root"},
        std::tuple{&options_.shared_root, &shared_root_, "shared_root"}}) {
    if (root->empty()) continue;
    std::error_code error;
    *canonical = std::filesystem::canonical(*root, error);
    if (error) return std::string(field) + " = \"" + root->string() + "\": " + error.message();
  }
  const std::optional<BindAddress> address = ParseBindAddress(options_.bind_address, options_.port);
  if (!address) return "bind_address = \"" + options_.bind_address + "\" is not an IP address";
  if (auto why = ProbeBind(*address, options_.bind_address, options_.port)) return why;

  lws_set_log_level(LLL_ERR | LLL_WARN, &EmitLwsLog);
  // tx_packet_size: lws would otherwise cut each write into 4 KiB sends and buffer the rest.
  protocols_[0] = {"http",
                   &Impl::Callback,
                   sizeof(PerSessionData),
                   0,
                   0,
                   nullptr,
                   static_cast<size_t>(options_.write_chunk_bytes)};
  protocols_[1] = {};

  lws_context_creation_info info;
  std::memset(&info, 0, sizeof info);
  // lws maps an IPv4 bind address wrongly onto an IPv6 socket: keep IPv4 addresses on IPv4.
  info.options = LWS_SERVER_OPTION_EXPLICIT_VHOSTS |
                 (address->family == AF_INET ? LWS_SERVER_OPTION_DISABLE_IPV6 : 0);
  info.user = this;
  info.max_http_header_data = static_cast<unsigned short>(options_.max_header_bytes);
  info.timeout_secs = static_cast<unsigned>(options_.stream_stall_timeout_s);
  info.port = CONTEXT_PORT_NO_LISTEN;
  context_ = lws_create_context(&info);
  if (!context_) return std::string("libwebsockets could not create its context");

  info.port = options_.port;
  info.iface = address->any ? nullptr : options_.bind_address.c_str();
  info.protocols = protocols_;
  info.vhost_name = "rovdepth";
  info.server_string = "rovdepth";
  vhost_ = lws_create_vhost(context_, &info);
  if (!vhost_) {
    lws_context_destroy(context_);
    context_ = nullptr;
    return "cannot listen on " + HostPort(options_.bind_address, options_.port) +
           " (libwebsockets failed to create the listening socket)";
  }
  port_ = lws_get_vhost_listen_port(vhost_);
  {
    std::lock_guard lock(wake_target_->mutex);
    wake_target_->context = context_;
  }
  backend_.SetWakeCallback([target = wake_target_] { target->Wake(); });
  return std::nullopt;
}

int HttpServer::Impl::Callback(lws* wsi, lws_callback_reasons reason, void* user, void* in,
                               size_t len) {
  if (!wsi) return 0;
  auto* data = static_cast<PerSessionData*>(user);
  Impl* self = static_cast<Impl*>(lws_context_user(lws_get_context(wsi)));
  if (!self) return lws_callback_http_dummy(wsi, reason, user, in, len);
  Session* session = data ? data->session : nullptr;
  WebSocketHub::Client* websocket = data ? data->websocket : nullptr;
  // No exception may unwind through lws: one that escapes a handler closes that connection.
  try {
    switch (reason) {
      case LWS_CALLBACK_HTTP:
        return self->OnRequest(wsi, data, std::string_view(static_cast<const char*>(in), len));
      case LWS_CALLBACK_HTTP_WRITEABLE:
        return session ? self->OnWritable(*session) : 0;
      case LWS_CALLBACK_TIMER:
        if (websocket) return self->websockets_.OnTimer(*websocket);
        return session ? self->OnTimer(*session) : 0;
      case LWS_CALLBACK_HTTP_BODY:
        return session ? self->OnBody(*session, std::string_view(static_cast<const char*>(in), len))
                       : 0;
      case LWS_CALLBACK_HTTP_BODY_COMPLETION:
        if (session) self->OnBodyComplete(*session);
        return 0;
      // WebSockets: a browser names no subprotocol, so lws binds them to this first protocol.
      case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION:
        return self->AcceptWebSocket(wsi, data) ? 0 : 1;
      case LWS_CALLBACK_ESTABLISHED: {
        if (!data) return -1;
        char uri[64] = {};
        lws_hdr_copy(wsi, uri, sizeof uri, WSI_TOKEN_GET_URI);
        const std::optional<WebSocketEndpoint> endpoint = WebSocketEndpointOf(uri);
        if (!endpoint) return -1;
        data->websocket = self->websockets_.OnEstablished(wsi, *endpoint);
        return 0;
      }
      case LWS_CALLBACK_RECEIVE:
        return websocket ? self->websockets_.OnReceive(*websocket, in, len) : -1;
      case LWS_CALLBACK_SERVER_WRITEABLE:
        return websocket ? self->websockets_.OnWritable(*websocket) : 0;
      case LWS_CALLBACK_CLOSED:
        if (data) {
          self->websockets_.OnClosed(data->websocket);
          data->websocket = nullptr;
        }
        return 0;
      case LWS_CALLBACK_EVENT_WAIT_CANCELLED:
        self->OnWake();
        return 0;
      case LWS_CALLBACK_CLOSED_HTTP:
      case LWS_CALLBACK_HTTP_DROP_PROTOCOL:
        self->OnClosed(data);
        return 0;
      default:
        return lws_callback_http_dummy(wsi, reason, user, in, len);
    }
  } catch (const std::exception& error) {
    self->error_log_.Write(log::Level::kError, "net",
                           std::string("request failed: ") + error.what());
  } catch (...) {
    self->error_log_.Write(log::Level::kError, "net", "request failed: unknown exception");
  }
  return -1;
}

int HttpServer::Impl::OnRequest(lws* wsi, PerSessionData* data, std::string_view path) {
  if (!data) return -1;
  if (!data->session)
    data->session = new Session(wsi, static_cast<size_t>(options_.write_chunk_bytes));
  Session& session = *data->session;
  // A request that lws parsed while the previous answer is still open (pipelined behind a
  // stream or a waiting snapshot): answers cannot be interleaved, so the connection ends.
  if (session.state != Session::State::kIdle) return -1;
  session.BeginRequest(MethodOf(wsi));
  RequestHead head;
  head.method = session.method;
  head.path = path;
  head.query_bytes =
      static_cast<size_t>(std::max(0, lws_hdr_total_length(wsi, WSI_TOKEN_HTTP_URI_ARGS)));
  head.has_body_header = lws_hdr_total_length(wsi, WSI_TOKEN_HTTP_CONTENT_LENGTH) > 0 ||
                         lws_hdr_total_length(wsi, WSI_TOKEN_HTTP_TRANSFER_ENCODING) > 0;
  // "Content-Length: 0" is no body: lws calls back for none. (A length that is not a number is
  // refused by CheckBodyHead before anything is read.)
  const bool body_follows =
      lws_hdr_total_length(wsi, WSI_TOKEN_HTTP_TRANSFER_ENCODING) > 0 ||
      std::strtoull(HeaderValue(wsi, WSI_TOKEN_HTTP_CONTENT_LENGTH).c_str(), nullptr, 10) > 0;
  head.token_in_query = QueryHasToken(wsi, head.query_bytes);
  const RouteDecision decision = DecideRoute(head, static_cast<size_t>(options_.max_url_bytes));
  session.close_after = decision.close_after;
  session.is_api = decision.is_api;
  if (decision.error) {
    if (!decision.allow.empty()) session.AddHeader("allow:", decision.allow);
    RespondError(session, decision.error->status, decision.error->code, decision.error->message);
    return 0;
  }
  session.need = decision.need;
  session.handler = decision.handler;
  session.name = std::string(decision.name);
  // A refusal before the body is read leaves it unread: the connection cannot go on.
  const bool body_unread = !decision.body_type.empty() && body_follows;

  // Access, in one place, before any handler (access.h).
  const std::string authorization = HeaderValue(wsi, WSI_TOKEN_HTTP_AUTHORIZATION);
  const std::string origin = HeaderValue(wsi, WSI_TOKEN_ORIGIN);
  const std::string host = HeaderValue(wsi, WSI_TOKEN_HOST);
  session.cookie = HeaderValue(wsi, WSI_TOKEN_HTTP_COOKIE);
  char peer[64] = {};
  lws_get_peer_simple(wsi, peer, sizeof peer);
  session.client_address = peer;
  AccessRequest access_request;
  access_request.need = decision.need;
  access_request.authorization = authorization;
  access_request.cookie = session.cookie;
  access_request.origin = origin;
  access_request.host = host;
  access_request.client_address = session.client_address;
  const AccessDecision access = access_.Check(access_request, AccessControl::Clock::now());
  if (access.refusal) {
    if (access.www_authenticate)
      session.AddHeader("www-authenticate:", "Bearer realm=\"rovdepth\"");
    if (access.retry_after_s > 0)
      session.AddHeader("retry-after:", std::to_string(access.retry_after_s));
    if (access.refusal->status == 401 && !authorization.empty())
      login_log_.Write(log::Level::kWarning, "access",
                       "refused a bearer token from " + session.client_address);
    session.close_after = session.close_after || body_unread;
    RespondError(session, access.refusal->status, access.refusal->code, access.refusal->message);
    return 0;
  }
  session.role = access.role;
  session.role_by_cookie = access.by_cookie;
  if (access.bearer_rejected)
    login_log_.Write(log::Level::kWarning, "access",
                     "an Authorization header that is no role's asked who it is, from " +
                         session.client_address);

  if (IsParameterRoute(decision.handler) && !parameters_) {
    session.close_after = session.close_after || body_unread;
    RespondError(session, 404, "not_found", "no parameter API on this server");
    return 0;
  }
  if ((decision.handler == RouteHandler::kLayouts || decision.handler == RouteHandler::kLayout) &&
      !layouts_) {
    session.close_after = session.close_after || body_unread;
    RespondError(session, 404, "not_found", "no layout store on this server");
    return 0;
  }
  if (decision.handler == RouteHandler::kRecording && !recordings_) {
    session.close_after = session.close_after || body_unread;
    RespondError(session, 404, "not_found", "no recording on this server");
    return 0;
  }
  if ((decision.handler == RouteHandler::kCalibration ||
       decision.handler == RouteHandler::kCalibrationAction) &&
      !calibration_) {
    session.close_after = session.close_after || body_unread;
    RespondError(session, 404, "not_found", "no calibration on this server");
    return 0;
  }
  if (decision.body_type.empty()) {
    Dispatch(session, decision.rest, nullptr);
    return 0;
  }
  // The route reads a body: its type and size from the head first, then the bytes.
  const std::string transfer_encoding = HeaderValue(wsi, WSI_TOKEN_HTTP_TRANSFER_ENCODING);
  if (auto refusal = CheckBodyHead(HeaderValue(wsi, WSI_TOKEN_HTTP_CONTENT_TYPE),
                                   HeaderValue(wsi, WSI_TOKEN_HTTP_CONTENT_LENGTH),
                                   transfer_encoding, decision.body_type, kMaxRequestBodyBytes)) {
    session.close_after = session.close_after || body_unread;
    RespondError(session, refusal->status, refusal->code, refusal->message);
    return 0;
  }
  session.state = Session::State::kReadingBody;
  if (!body_follows) {  // no body at all: lws will not call back for one
    OnBodyComplete(session);
    return 0;
  }
  if (!transfer_encoding.empty()) {
    // lws 4.1 passes a chunked body on with its framing and never says where it ends: it is
    // decoded here, and the connection closes after the answer (lws cannot be told that the
    // bytes after it are the next request).
    session.chunked.emplace(kMaxRequestBodyBytes);
    session.close_after = true;
  }
  return 0;
}

int HttpServer::Impl::OnBody(Session& session, std::string_view bytes) {
  // Bodies of routes that do not read them (or of refused requests) are dropped; the connection
  // closes after the answer.
  if (session.state != Session::State::kReadingBody) return 0;
  if (session.chunked) {
    switch (session.chunked->Feed(bytes, session.request_body)) {
      case ChunkedBodyDecoder::Result::kMore:
        return 0;
      case ChunkedBodyDecoder::Result::kDone:
        OnBodyComplete(session);
        return 0;
      case ChunkedBodyDecoder::Result::kTooLarge:
        session.request_body.clear();
        RespondError(session, 413, "body_too_large", session.chunked->error());
        return 0;
      case ChunkedBodyDecoder::Result::kMalformed:
        session.request_body.clear();
        RespondError(session, 400, "bad_chunked_body", session.chunked->error());
        return 0;
    }
    return 0;
  }
  // lws counts Content-Length for us; more than it said (or than the limit) cannot come, but
  // the limit is kept here too.
  if (session.request_body.size() + bytes.size() > kMaxRequestBodyBytes) {
    session.close_after = true;
    session.request_body.clear();
    RespondError(
        session, 413, "body_too_large",
        "the body has more than " + std::to_string(kMaxRequestBodyBytes) + " bytes, the limit");
    return 0;
  }
  session.request_body.append(bytes);
  return 0;
}

void HttpServer::Impl::OnBodyComplete(Session& session) {
  // lws's completion of a chunked body never comes (it does not know its end), and one after an
  // answer already begun (a refusal while reading) or of a body nobody reads is ignored.
  if (session.state != Session::State::kReadingBody) return;
  session.state = Session::State::kIdle;
  std::variant<nlohmann::json, JsonBodyError> parsed = ParseJsonBody(session.request_body);
  session.request_body.clear();
  if (auto* error = std::get_if<JsonBodyError>(&parsed)) {
    nlohmann::json envelope =
        ErrorDocument(error->error.status, error->error.code, error->error.message);
    if (error->at_byte) envelope["error"]["at_byte"] = *error->at_byte;
    RespondJson(session, error->error.status, envelope);
    return;
  }
  Dispatch(session, {}, &std::get<nlohmann::json>(parsed));
}

void HttpServer::Impl::Dispatch(Session& session, std::string_view rest,
                                const nlohmann::json* body) {
  switch (session.handler) {
    case RouteHandler::kStatus:
      ServeStatus(session, rest);
      break;
    case RouteHandler::kOverlaySnapshot:
      ServeOverlaySnapshot(session, rest);
      break;
    case RouteHandler::kDistanceSnapshot:
      ServeDistanceSnapshot(session, rest);
      break;
    case RouteHandler::kCloudPlySnapshot:
      ServeSnapshot(session, SnapshotKind::kCloudPly);
      break;
    case RouteHandler::kOverlayStream:
      ServeStream(session, ProductKind::kOverlayVideo);
      break;
    case RouteHandler::kLeftStream:
      ServeStream(session, ProductKind::kLeftVideo);
      break;
    case RouteHandler::kRightStream:
      ServeStream(session, ProductKind::kRightVideo);
      break;
    case RouteHandler::kDistanceStream:
      ServeStream(session, ProductKind::kDistanceVideo);
      break;
    case RouteHandler::kSharedFile:
      ServeSharedFile(session, rest);
      break;
    case RouteHandler::kWebFile:
      ServeWebFile(session, rest);
      break;
    case RouteHandler::kOpenApi:
      ServeFile(session, shared_root_, "openapi.json");
      break;
    case RouteHandler::kSession:
      ServeSession(session, body);
      break;
    case RouteHandler::kParams:
    case RouteHandler::kParamsSchema:
    case RouteHandler::kParamsHistory:
    case RouteHandler::kPresets:
    case RouteHandler::kPreset:
    case RouteHandler::kPresetApply:
      ServeParameterRoute(session, body);
      break;
    case RouteHandler::kLayouts:
    case RouteHandler::kLayout:
      ServeLayoutRoute(session, body);
      break;
    case RouteHandler::kRecording:
      ServeRecordingRoute(session, body);
      break;
    case RouteHandler::kCalibration:
    case RouteHandler::kCalibrationAction:
      ServeCalibrationRoute(session, body);
      break;
  }
}

void HttpServer::Impl::ServeParameterRoute(Session& session, const nlohmann::json* body) {
  ParameterApi& api = *parameters_;
  // The access check granted the pilot for every write; reads may be anonymous (open reads).
  const Role role = session.role.value_or(Role::kObserver);
  const bool read = session.method == Method::kGet || session.method == Method::kHead;
  static const nlohmann::json kNoBody = nlohmann::json::object();
  const nlohmann::json& document = body ? *body : kNoBody;
  // An exception from the implementation is its bug: a 500 for this request, the server goes on.
  try {
    switch (session.handler) {
      case RouteHandler::kParams:
        if (read)
          RespondJson(session, 200, api.Params());
        else
          RespondAnswer(session, api.PatchParams(document, role));
        return;
      case RouteHandler::kParamsSchema:
        RespondJson(session, 200, api.ParamsSchema());
        return;
      case RouteHandler::kParamsHistory:
        RespondJson(session, 200, api.ParamsHistory());
        return;
      case RouteHandler::kPresets:
        RespondJson(session, 200, api.Presets());
        return;
      case RouteHandler::kPreset:
        if (read) {
          RespondAnswer(session, api.GetPreset(session.name));
        } else if (session.method == Method::kPut) {
          const ApiAnswer answer = api.PutPreset(session.name, document, role);
          if (answer.status == 201)
            session.AddHeader("location:", "/api/v1/presets/" + session.name);
          RespondAnswer(session, answer);
        } else {
          RespondAnswer(session, api.DeletePreset(session.name, role));
        }
        return;
      case RouteHandler::kPresetApply:
        RespondAnswer(session, api.ApplyPreset(session.name, role));
        return;
      default:
        break;
    }
  } catch (const std::exception& error) {
    error_log_.Write(log::Level::kError, "net",
                     std::string("the parameter API failed: ") + error.what());
  }
  RespondError(session, 500, "internal_error", "the parameter API failed (see the server log)");
}

void HttpServer::Impl::ServeLayoutRoute(Session& session, const nlohmann::json* body) {
  LayoutApi& layouts = *layouts_;
  const Role role = session.role.value_or(Role::kObserver);
  static const nlohmann::json kNoBody = nlohmann::json::object();
  const nlohmann::json& document = body ? *body : kNoBody;
  // An exception from the implementation is its bug: a 500 for this request, the server goes on.
  try {
    if (session.handler == RouteHandler::kLayouts) {
      RespondJson(session, 200, layouts.Layouts());
    } else if (session.method == Method::kGet || session.method == Method::kHead) {
      RespondAnswer(session, layouts.GetLayout(session.name));
    } else if (session.method == Method::kPut) {
      const ApiAnswer answer = layouts.PutLayout(session.name, document, role);
      if (answer.status == 201) session.AddHeader("location:", "/api/v1/layouts/" + session.name);
      RespondAnswer(session, answer);
    } else {
      RespondAnswer(session, layouts.DeleteLayout(session.name, role));
    }
    return;
  } catch (const std::exception& error) {
    error_log_.Write(log::Level::kError, "net",
                     std::string("the layout store failed: ") + error.what());
  }
  RespondError(session, 500, "internal_error", "the layout store failed (see the server log)");
}

void HttpServer::Impl::ServeRecordingRoute(Session& session, const nlohmann::json* body) {
  const Role role = session.role.value_or(Role::kObserver);
  static const nlohmann::json kNoBody = nlohmann::json::object();
  // An exception from the implementation is its bug: a 500 for this request, the server goes on.
  try {
    if (session.method == Method::kPost) {
      const ApiAnswer answer = recordings_->Control(body ? *body : kNoBody, role);
      RespondAnswer(session, answer);
    } else {
      RespondJson(session, 200, recordings_->Recording());
    }
    return;
  } catch (const std::exception& error) {
    error_log_.Write(log::Level::kError, "net",
                     std::string("the recorder failed: ") + error.what());
  }
  RespondError(session, 500, "internal_error", "the recorder failed (see the server log)");
}

void HttpServer::Impl::ServeCalibrationRoute(Session& session, const nlohmann::json* body) {
  const Role role = session.role.value_or(Role::kObserver);
  static const nlohmann::json kNoBody = nlohmann::json::object();
  // An exception from the implementation is its bug: a 500 for this request, the server goes on.
  try {
    if (session.handler == RouteHandler::kCalibrationAction)
      RespondAnswer(session, calibration_->Control(session.name, body ? *body : kNoBody, role));
    else
      RespondJson(session, 200, calibration_->Calibration());
    return;
  } catch (const std::exception& error) {
    error_log_.Write(log::Level::kError, "net",
                     std::string("the calibration failed: ") + error.what());
  }
  RespondError(session, 500, "internal_error", "the calibration failed (see the server log)");
}

void HttpServer::Impl::ServeSession(Session& session, const nlohmann::json* body) {
  if (session.method == Method::kGet || session.method == Method::kHead) {
    // Who is asking, as the access check found it (Need::kIdentify never refuses for lack of a
    // role): the page decides from this what to offer, the server still checks every write.
    const bool by_cookie = session.role && session.role_by_cookie;
    RespondJson(session, 200,
                {{"role", session.role ? nlohmann::json(RoleName(*session.role)) : nullptr},
                 {"via", !session.role ? nlohmann::json(nullptr)
                                       : nlohmann::json(by_cookie ? "cookie" : "bearer")},
                 {"open_reads", options_.access.open_reads},
                 {"can_write", session.role == Role::kPilot}});
    return;
  }
  if (session.method == Method::kDelete) {
    const bool ended = access_.Logout(session.cookie);
    if (ended)
      log::Info("access", "session ended from ", session.client_address, " (",
                access_.session_count(), " open)");
    session.AddHeader("set-cookie:", AccessControl::ExpiredSessionCookie());
    session.status = 204;
    session.content_length = 0;
    session.content_type = "application/json";
    session.AddHeader("cache-control:", "no-store");
    BeginResponse(session);
    return;
  }
  // POST {"token": "..."}: the token is never echoed, not even in a refusal.
  const nlohmann::json* token =
      body && body->is_object() && body->size() == 1 && body->contains("token") ? &(*body)["token"]
                                                                                : nullptr;
  if (!token || !token->is_string()) {
    nlohmann::json envelope = ErrorDocument(
        422, "invalid_body", "the body must be {\"token\": \"<pilot or observer token>\"}");
    envelope["error"]["problems"] = nlohmann::json::array(
        {{{"path", "/token"}, {"expected", "a string, the only key of the object"}}});
    RespondJson(session, 422, envelope);
    return;
  }
  const LoginResult login = access_.Login(token->get_ref<const std::string&>(),
                                          session.client_address, AccessControl::Clock::now());
  if (login.refusal) {
    if (login.refusal->status == 401) {
      session.AddHeader("www-authenticate:", "Bearer realm=\"rovdepth\"");
      login_log_.Write(log::Level::kWarning, "access",
                       "failed login from " + session.client_address);
    }
    if (login.retry_after_s > 0)
      session.AddHeader("retry-after:", std::to_string(login.retry_after_s));
    RespondError(session, login.refusal->status, login.refusal->code, login.refusal->message);
    return;
  }
  log::Info("access", RoleName(login.role), " session started from ", session.client_address, " (",
            access_.session_count(), " open)");
  session.AddHeader("set-cookie:",
                    AccessControl::SessionCookie(login.session_id, login.lifetime_s));
  RespondJson(session, 200, {{"role", RoleName(login.role)}, {"expires_in_s", login.lifetime_s}});
}

void HttpServer::Impl::RespondJson(Session& session, int status, const nlohmann::json& document) {
  session.status = status;
  session.text = document.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  session.body = Session::Body::kText;
  session.content_type = "application/json";
  session.content_length = static_cast<int64_t>(session.text.size());
  session.AddHeader("cache-control:", "no-store");
  BeginResponse(session);
}

void HttpServer::Impl::RespondAnswer(Session& session, const ApiAnswer& answer) {
  if (answer.status < 200 || answer.status > 599) {
    error_log_.Write(log::Level::kError, "net",
                     "the parameter API answered status " + std::to_string(answer.status));
    RespondError(session, 500, "internal_error", "the parameter API gave no valid answer");
    return;
  }
  if (answer.status == 204) {
    session.status = 204;
    session.content_type = "application/json";
    session.content_length = 0;
    session.AddHeader("cache-control:", "no-store");
    BeginResponse(session);
    return;
  }
  RespondJson(session, answer.status, answer.body);
}

void HttpServer::Impl::ServeStatus(Session& session, std::string_view) {
  session.text = backend_.Status().dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  session.body = Session::Body::kText;
  session.content_type = "application/json";
  session.content_length = static_cast<int64_t>(session.text.size());
  session.AddHeader("cache-control:", "no-store");
  BeginResponse(session);
}

void HttpServer::Impl::ServeSnapshot(Session& session, SnapshotKind kind) {
  std::shared_ptr<const EncodedImage> image = LatestOf(kind);
  // While the stream has viewers every frame's overlay is encoded: the latest is current.
  const bool current = kind == SnapshotKind::kOverlay && overlay_viewers_ > 0;
  if (image && (current || session.method == Method::kHead)) {
    RespondImage(session, kind, std::move(image));
    return;
  }
  if (session.method == Method::kHead) {
    RespondError(session, 503, "no_frame", "no frame has been made yet");
    return;
  }
  session.snapshot_kind = kind;
  session.snapshot_had_image = image != nullptr;
  session.snapshot_after_sequence = image ? image->sequence : 0;
  session.state = Session::State::kWaitingForFrame;
  snapshot_waiters_.push_back(&session);
  lws_set_timeout(session.wsi, NO_PENDING_TIMEOUT, 0);  // the snapshot timer below is the limit
  session.snapshot_deadline_us =
      lws_now_usecs() + static_cast<lws_usec_t>(options_.snapshot_timeout_ms) * 1000;
  lws_set_timer_usecs(session.wsi,
                      std::min(kPeerCheckPeriodUs, session.snapshot_deadline_us - lws_now_usecs()));
  backend_.RequestSnapshot(kind);
}

int HttpServer::Impl::OnTimer(Session& session) {
  const bool waiting = session.state == Session::State::kWaitingForFrame;
  if (!waiting && session.state != Session::State::kStreaming) return 0;
  const lws_usec_t now = lws_now_usecs();
  if (waiting && now >= session.snapshot_deadline_us) {
    OnSnapshotTimeout(session);
    return 0;
  }
  // A viewer has nothing more to say: unread input (which lws would spin on) ends the stream.
  // A pipelined request behind a waiting snapshot is read once the snapshot is answered.
  const PeerState peer = PeekPeer(session.wsi);
  if (peer == PeerState::kClosed || (peer == PeerState::kSentData && !waiting)) return -1;
  // A viewer with its own rate may be due for the frame it was held back from.
  if (!waiting && session.stream_fps && !session.part_in_progress)
    lws_callback_on_writable(session.wsi);
  lws_set_timer_usecs(session.wsi,
                      waiting ? std::min(kPeerCheckPeriodUs, session.snapshot_deadline_us - now)
                              : kPeerCheckPeriodUs);
  return 0;
}

void HttpServer::Impl::OnSnapshotTimeout(Session& session) {
  if (session.state != Session::State::kWaitingForFrame) return;
  RemoveWaiter(&session);
  std::shared_ptr<const EncodedImage> image = LatestOf(session.snapshot_kind);
  // No newer frame in time: the latest one is still the best answer; X-Timestamp tells its age.
  if (image) {
    RespondImage(session, session.snapshot_kind, std::move(image));
    return;
  }
  RespondError(session, 503, "no_frame",
               std::string("no ") + NameOf(session.snapshot_kind) + " frame within " +
                   std::to_string(options_.snapshot_timeout_ms) + " ms");
}

void HttpServer::Impl::RespondImage(Session& session, SnapshotKind kind,
                                    std::shared_ptr<const EncodedImage> image) {
  char timestamp[32];
  FormatUnixSeconds(image->capture_unix_us, timestamp, sizeof timestamp);
  session.content_type = ContentTypeOf(kind);
  if (kind == SnapshotKind::kCloudPly)
    session.AddHeader("content-disposition:", "attachment; filename=\"cloud-" +
                                                  std::to_string(image->frame_sequence) + ".ply\"");
  session.content_length = static_cast<int64_t>(image->bytes.size());
  session.AddHeader("cache-control:", "no-store");
  session.AddHeader("x-timestamp:", timestamp);
  // The stereo frame shown, as in the stream parts and telemetry (not the image's own count).
  session.AddHeader("x-frame-sequence:", std::to_string(image->frame_sequence));
  if (kind != SnapshotKind::kCloudPly) {
    const MeasurementHeaders measurement = FormatMeasurementHeaders(image->measurement);
    for (size_t i = 0; i < measurement.count; ++i)
      session.AddHeader(measurement.fields[i].lws_name, measurement.fields[i].value);
  }
  session.image = std::move(image);
  session.body = Session::Body::kImage;
  BeginResponse(session);
}

void HttpServer::Impl::RefuseUpgrade(lws* wsi, const HttpError& refusal, int retry_after_s) {
  const std::string body = ErrorEnvelope(refusal.status, refusal.code, refusal.message);
  std::vector<unsigned char> buffer(LWS_PRE + 1024 + body.size());
  unsigned char* start = buffer.data() + LWS_PRE;
  unsigned char* p = start;
  unsigned char* end = buffer.data() + buffer.size();
  if (lws_add_http_common_headers(wsi, static_cast<unsigned>(refusal.status), "application/json",
                                  body.size(), &p, end))
    return;
  if (refusal.status == 401 &&
      lws_add_http_header_by_name(
          wsi, reinterpret_cast<const unsigned char*>("www-authenticate:"),
          reinterpret_cast<const unsigned char*>("Bearer realm=\"rovdepth\""), 23, &p, end))
    return;
  if (retry_after_s > 0) {
    const std::string seconds = std::to_string(retry_after_s);
    if (lws_add_http_header_by_name(wsi, reinterpret_cast<const unsigned char*>("retry-after:"),
                                    reinterpret_cast<const unsigned char*>(seconds.data()),
                                    static_cast<int>(seconds.size()), &p, end))
      return;
  }
  if (lws_finalize_http_header(wsi, &p, end)) return;
  std::memcpy(p, body.data(), body.size());
  p += body.size();
  // One write of headers and body; the connection closes when the filter refuses.
  lws_write(wsi, start, static_cast<size_t>(p - start), LWS_WRITE_HTTP_FINAL);
}

bool HttpServer::Impl::AcceptWebSocket(lws* wsi, PerSessionData* data) {
  if (!data) return false;
  char uri[64] = {};
  if (lws_hdr_copy(wsi, uri, sizeof uri, WSI_TOKEN_GET_URI) < 0) return false;
  if (!WebSocketEndpointOf(uri).has_value()) return false;
  // The same access check as every HTTP request (access.h): a role unless reads are open, and
  // a page of another Origin is refused (a browser sends any site's socket our cookie).
  // The header strings live here: AccessRequest only views them.
  const std::string authorization = HeaderValue(wsi, WSI_TOKEN_HTTP_AUTHORIZATION);
  const std::string cookie = HeaderValue(wsi, WSI_TOKEN_HTTP_COOKIE);
  const std::string origin = HeaderValue(wsi, WSI_TOKEN_ORIGIN);
  const std::string host = HeaderValue(wsi, WSI_TOKEN_HOST);
  char peer[64] = {};
  lws_get_peer_simple(wsi, peer, sizeof peer);
  AccessRequest request;
  request.need = Need::kSocket;
  request.authorization = authorization;
  request.cookie = cookie;
  request.origin = origin;
  request.host = host;
  request.client_address = peer;
  const AccessDecision access = access_.Check(request, AccessControl::Clock::now());
  if (access.refusal) {
    login_log_.Write(log::Level::kWarning, "access",
                     std::string("refused a WebSocket upgrade of ") + uri + " from " + peer + ": " +
                         access.refusal->message);
    // The upgrade is still HTTP at this point: answer it as such (401/403/429, the error
    // envelope), so that a client learns why, then close.
    RefuseUpgrade(wsi, *access.refusal, access.retry_after_s);
    return false;
  }
  return true;
}

void HttpServer::Impl::CountStreamViewers() {
  int overlay = 0;
  std::map<ProductKey, int> counts;
  for (const Session* viewer : streams_) {
    if (viewer->stream_product)
      ++counts[*viewer->stream_product];
    else
      ++overlay;
  }
  if (overlay != overlay_viewers_) backend_.SetOverlayViewers(overlay);
  overlay_viewers_ = overlay;
  // Tell the backend of every variant whose count changed (0 for those that lost the last one).
  for (const auto& [key, count] : stream_product_counts_)
    if (!counts.contains(key)) backend_.SetProductSubscribers(key, 0);
  for (const auto& [key, count] : counts) {
    auto it = stream_product_counts_.find(key);
    if (it == stream_product_counts_.end() || it->second != count)
      backend_.SetProductSubscribers(key, count);
  }
  stream_product_counts_ = std::move(counts);
}

void HttpServer::Impl::ServeStream(Session& session, ProductKind kind) {
  // lws keeps each name=value of the query as a fragment (and lws_hdr_copy joins them with
  // ','): put them back together with '&'.
  std::string query;
  char fragment[1024];
  for (int index = 0;; ++index) {
    const int n = lws_hdr_copy_fragment(session.wsi, fragment, sizeof fragment,
                                        WSI_TOKEN_HTTP_URI_ARGS, index);
    if (n < 0) break;
    if (!query.empty()) query += '&';
    query.append(fragment, static_cast<size_t>(n));
  }
  auto parsed = ParseStreamQuery(query);
  if (auto* error = std::get_if<HttpError>(&parsed)) {
    RespondError(session, error->status, error->code, error->message);
    return;
  }
  const StreamQuery& wanted = std::get<StreamQuery>(parsed);
  // The plain overlay stream is the pipeline's own overlay (snapshots share it); any other
  // video or size or quality is a product variant.
  session.stream_product.reset();
  if (kind != ProductKind::kOverlayVideo || wanted.width_px || wanted.jpeg_quality)
    session.stream_product =
        ProductKey{kind, wanted.width_px.value_or(0), wanted.jpeg_quality.value_or(0)};
  session.stream_fps = wanted.fps;
  session.last_part_us = 0;
  session.content_type = "multipart/x-mixed-replace;boundary=" + std::string(kMjpegBoundary);
  session.content_length = -1;
  session.AddHeader("cache-control:", "no-store, no-cache, must-revalidate");
  session.body = Session::Body::kStream;
  session.part_in_progress = false;
  session.sent_any_part = false;
  if (session.method == Method::kGet) {
    streams_.push_back(&session);
    CountStreamViewers();
  }
  BeginResponse(session);
}

void HttpServer::Impl::ServeFile(Session& session, const std::filesystem::path& root,
                                 std::string_view rest) {
  if (root.empty()) {
    RespondError(session, 404, "not_found", "no files are served here");
    return;
  }
  auto resolved = ResolveFileUnder(root, rest);
  if (auto* error = std::get_if<HttpError>(&resolved)) {
    RespondError(session, error->status, error->code, error->message);
    return;
  }
  const std::filesystem::path& file = std::get<std::filesystem::path>(resolved);
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  struct stat info {};
  if (fd < 0 || ::fstat(fd, &info) != 0 || !S_ISREG(info.st_mode)) {
    if (fd >= 0) ::close(fd);
    RespondError(session, 404, "not_found", "cannot open /" + std::string(rest.substr(0, 200)));
    return;
  }
  session.file_fd = fd;
  session.body = Session::Body::kFile;
  session.content_type = ContentTypeFor(file);
  session.content_length = static_cast<int64_t>(info.st_size);
  // The page must follow the server's version at once: revalidate every time.
  session.AddHeader("cache-control:", "no-cache");
  BeginResponse(session);
}

void HttpServer::Impl::RespondError(Session& session, int status, std::string_view code,
                                    std::string_view message) {
  session.status = status;
  session.text = ErrorEnvelope(status, code, message);
  session.body = Session::Body::kText;
  session.content_type = "application/json";
  session.content_length = static_cast<int64_t>(session.text.size());
  session.AddHeader("cache-control:", "no-store");
  BeginResponse(session);
}

void HttpServer::Impl::BeginResponse(Session& session) {
  // Only answers that anyone may read anyway (open reads, GET/HEAD) allow every origin; writes,
  // logins and closed reads never do, so another site's script cannot read what a role sees.
  if (session.need == Need::kRead && options_.access.open_reads &&
      (session.method == Method::kGet || session.method == Method::kHead))
    session.AddHeader("access-control-allow-origin:", "*");
  session.state = Session::State::kSendingHeaders;
  lws_callback_on_writable(session.wsi);
}

int HttpServer::Impl::OnWritable(Session& session) {
  switch (session.state) {
    case Session::State::kSendingHeaders:
      return WriteHeaders(session);
    case Session::State::kSendingBody:
      return WriteBody(session);
    case Session::State::kStreaming:
      return WriteStream(session);
    case Session::State::kIdle:
    case Session::State::kReadingBody:
    case Session::State::kWaitingForFrame:
      return 0;  // a writeable callback nobody asked for
  }
  return 0;
}

int HttpServer::Impl::WriteHeaders(Session& session) {
  unsigned char* start = session.start();
  unsigned char* p = start;
  unsigned char* end = start + session.chunk_capacity();
  const lws_filepos_t length = session.content_length < 0
                                   ? LWS_ILLEGAL_HTTP_CONTENT_LEN
                                   : static_cast<lws_filepos_t>(session.content_length);
  if (lws_add_http_common_headers(session.wsi, static_cast<unsigned>(session.status),
                                  session.content_type.c_str(), length, &p, end))
    return -1;
  for (const auto& [name, value] : session.headers) {
    if (lws_add_http_header_by_name(session.wsi, reinterpret_cast<const unsigned char*>(name),
                                    reinterpret_cast<const unsigned char*>(value.data()),
                                    static_cast<int>(value.size()), &p, end))
      return -1;
  }
  // Without a length lws already says "connection: close".
  if (session.close_after && length != LWS_ILLEGAL_HTTP_CONTENT_LEN &&
      lws_add_http_header_by_token(session.wsi, WSI_TOKEN_CONNECTION,
                                   reinterpret_cast<const unsigned char*>("close"), 5, &p, end))
    return -1;
  if (lws_finalize_write_http_header(session.wsi, start, &p, end)) return -1;

  if (session.body == Session::Body::kStream) {
    if (session.method == Method::kHead) return -1;  // headers only; the stream has no end
    StartStreaming(session);
    return 0;
  }
  if (session.method == Method::kHead || session.content_length == 0)
    return FinishTransaction(session);
  session.state = Session::State::kSendingBody;
  lws_callback_on_writable(session.wsi);
  return 0;
}

int HttpServer::Impl::WriteBody(Session& session) {
  unsigned char* out = session.start();
  const uint64_t remaining = static_cast<uint64_t>(session.content_length) - session.body_sent;
  const size_t capacity =
      static_cast<size_t>(std::min<uint64_t>(remaining, session.chunk_capacity()));
  size_t n = 0;
  switch (session.body) {
    case Session::Body::kText: {
      const Segment text{reinterpret_cast<const unsigned char*>(session.text.data()),
                         session.text.size()};
      n = Gather({&text, 1}, session.body_sent, out, capacity);
      break;
    }
    case Session::Body::kImage: {
      const Segment bytes{session.image->bytes.data(), session.image->bytes.size()};
      n = Gather({&bytes, 1}, session.body_sent, out, capacity);
      break;
    }
    case Session::Body::kFile: {
      const ssize_t got = ::read(session.file_fd, out, capacity);
      n = got > 0 ? static_cast<size_t>(got) : 0;
      break;
    }
    case Session::Body::kNone:
    case Session::Body::kStream:
      break;
  }
  if (n == 0) return -1;  // the file shrank or failed: the promised length cannot be kept
  session.body_sent += n;
  const bool last = session.body_sent == static_cast<uint64_t>(session.content_length);
  if (lws_write(session.wsi, out, n, last ? LWS_WRITE_HTTP_FINAL : LWS_WRITE_HTTP) <
      static_cast<int>(n))
    return -1;
  if (last) return FinishTransaction(session);
  lws_set_timeout(session.wsi, PENDING_TIMEOUT_HTTP_CONTENT, options_.stream_stall_timeout_s);
  lws_callback_on_writable(session.wsi);
  return 0;
}

void HttpServer::Impl::StartStreaming(Session& session) {
  session.state = Session::State::kStreaming;
  // lws 4.1 does not read while a response is open, so it notices a viewer's close only when a
  // write fails (and polls the readable socket busily till then): a timer looks for the close.
  lws_set_timer_usecs(session.wsi, kPeerCheckPeriodUs);
  // Poll says writable only while less than this is unsent: the kernel would otherwise queue
  // megabytes (seconds of old frames) for a slow viewer, defeating "latest frame wins".
  const int unsent_limit = options_.stream_unsent_limit_bytes;
  ::setsockopt(lws_get_socket_fd(session.wsi), IPPROTO_TCP, TCP_NOTSENT_LOWAT, &unsent_limit,
               sizeof unsent_limit);
  lws_callback_on_writable(session.wsi);
}

bool HttpServer::Impl::BeginPart(Session& session) {
  std::shared_ptr<const EncodedImage> latest = LatestOfStream(session);
  if (!latest || (session.sent_any_part && latest->sequence == session.last_sent_sequence))
    return false;
  // The viewer's own rate (?fps=): a newer frame waits; the stream's timer asks again.
  const lws_usec_t now = lws_now_usecs();
  if (session.stream_fps && session.sent_any_part &&
      now - session.last_part_us < static_cast<lws_usec_t>(1e6 / *session.stream_fps))
    return false;
  session.last_part_us = now;
  session.part_header_size =
      FormatMjpegPartHeader(*latest, session.part_header, sizeof session.part_header);
  if (session.part_header_size == 0) return false;
  session.image = std::move(latest);
  session.part_offset = 0;
  session.part_in_progress = true;
  return true;
}

int HttpServer::Impl::WriteStream(Session& session) {
  if (!session.part_in_progress && !BeginPart(session)) {
    // Nothing new: wait (without a timeout) for OnWake to say a frame is there.
    lws_set_timeout(session.wsi, NO_PENDING_TIMEOUT, 0);
    return 0;
  }
  const Segment part[] = {
      {reinterpret_cast<const unsigned char*>(session.part_header), session.part_header_size},
      {session.image->bytes.data(), session.image->bytes.size()},
      {kCrLf, sizeof kCrLf}};
  const size_t total = part[0].size + part[1].size + part[2].size;
  unsigned char* out = session.start();
  const size_t n = Gather(part, session.part_offset, out, session.chunk_capacity());
  if (lws_write(session.wsi, out, n, LWS_WRITE_HTTP) < static_cast<int>(n)) return -1;
  session.part_offset += n;
  lws_set_timeout(session.wsi, PENDING_TIMEOUT_HTTP_CONTENT, options_.stream_stall_timeout_s);
  if (session.part_offset < total) {
    lws_callback_on_writable(session.wsi);
    return 0;
  }
  // Part done: let go of the frame; a newer one (if any) goes next, skipping those in between.
  session.part_in_progress = false;
  session.sent_any_part = true;
  session.last_sent_sequence = session.image->sequence;
  session.image.reset();
  const std::shared_ptr<const EncodedImage> latest = LatestOfStream(session);
  if (latest && latest->sequence != session.last_sent_sequence)
    lws_callback_on_writable(session.wsi);
  else
    lws_set_timeout(session.wsi, NO_PENDING_TIMEOUT, 0);
  return 0;
}

int HttpServer::Impl::FinishTransaction(Session& session) {
  const bool close = session.close_after;
  session.BeginRequest(Method::kOther);  // releases the image and the file
  if (close) return -1;
  return lws_http_transaction_completed(session.wsi) ? -1 : 0;
}

void HttpServer::Impl::OnWake() {
  websockets_.OnWake();
  for (Session* session : streams_) {
    const std::shared_ptr<const EncodedImage> latest = LatestOfStream(*session);
    if (!latest) continue;
    const bool is_new = !session->sent_any_part || latest->sequence != session->last_sent_sequence;
    if (session->state == Session::State::kStreaming && !session->part_in_progress && is_new)
      lws_callback_on_writable(session->wsi);
  }
  if (snapshot_waiters_.empty()) return;
  std::shared_ptr<const EncodedImage> latest[3];  // by SnapshotKind
  for (size_t i = 0; i < snapshot_waiters_.size();) {
    Session& session = *snapshot_waiters_[i];
    auto& image = latest[static_cast<int>(session.snapshot_kind)];
    if (!image) image = LatestOf(session.snapshot_kind);
    if (!image ||
        (session.snapshot_had_image && image->sequence == session.snapshot_after_sequence)) {
      ++i;
      continue;
    }
    snapshot_waiters_.erase(snapshot_waiters_.begin() + static_cast<std::ptrdiff_t>(i));
    lws_set_timer_usecs(session.wsi, LWS_SET_TIMER_USEC_CANCEL);
    RespondImage(session, session.snapshot_kind, image);
  }
}

void HttpServer::Impl::RemoveStream(Session* session) {
  auto it = std::find(streams_.begin(), streams_.end(), session);
  if (it == streams_.end()) return;
  streams_.erase(it);
  CountStreamViewers();
}

void HttpServer::Impl::RemoveWaiter(Session* session) {
  auto it = std::find(snapshot_waiters_.begin(), snapshot_waiters_.end(), session);
  if (it != snapshot_waiters_.end()) snapshot_waiters_.erase(it);
}

void HttpServer::Impl::OnClosed(PerSessionData* data) {
  if (!data || !data->session) return;
  RemoveStream(data->session);
  RemoveWaiter(data->session);
  delete data->session;
  data->session = nullptr;
}

std::optional<std::string> ServerOptions::Check() const {
  std::ostringstream why;
  in6_addr address6{};
  in_addr address4{};
  if (inet_pton(AF_INET, bind_address.c_str(), &address4) != 1 &&
      inet_pton(AF_INET6, bind_address.c_str(), &address6) != 1)
    why << "bind_address = \"" << bind_address
        << "\" is not an IPv4 or IPv6 address (e.g. 127.0.0.1, 0.0.0.0, ::1)";
  else if (port < 0 || port > 65535)
    why << "port = " << port << " is outside 0 .. 65535 (0 = any free port)";
  else if (!web_root.empty() && !std::filesystem::is_directory(web_root))
    why << "web_root = \"" << web_root.string() << "\" is not a folder";
  else if (!shared_root.empty() && !std::filesystem::is_directory(shared_root))
    why << "shared_root = \"" << shared_root.string() << "\" is not a folder";
  else if (max_header_bytes < 1024 || max_header_bytes > 32768)
    why << "max_header_bytes = " << max_header_bytes << " is outside 1024 .. 32768";
  else if (max_url_bytes < 16 || max_url_bytes > max_header_bytes / 2)
    why << "max_url_bytes = " << max_url_bytes << " is outside 16 .. max_header_bytes / 2 ("
        << max_header_bytes / 2 << ")";
  else if (snapshot_timeout_ms < 10 || snapshot_timeout_ms > 60000)
    why << "snapshot_timeout_ms = " << snapshot_timeout_ms << " is outside 10 .. 60000";
  else if (stream_stall_timeout_s < 1 || stream_stall_timeout_s > 3600)
    why << "stream_stall_timeout_s = " << stream_stall_timeout_s << " is outside 1 .. 3600";
  else if (write_chunk_bytes < 4096 || write_chunk_bytes > (1 << 20))
    why << "write_chunk_bytes = " << write_chunk_bytes << " is outside 4096 .. 1048576";
  else if (stream_unsent_limit_bytes < 4096 || stream_unsent_limit_bytes > (16 << 20))
    why << "stream_unsent_limit_bytes = " << stream_unsent_limit_bytes
        << " is outside 4096 .. 16777216";
  else if (auto access_problem = access.Check())
    why << "access: " << *access_problem;
  else
    return std::nullopt;
  return why.str();
}

HttpServer::HttpServer(const ServerOptions& options, Backend& backend, ParameterApi* parameters,
                       LayoutApi* layouts, RecordingApi* recordings, CalibrationApi* calibration)
    : impl_(
          std::make_unique<Impl>(options, backend, parameters, layouts, recordings, calibration)) {}
HttpServer::~HttpServer() = default;
std::optional<std::string> HttpServer::Start() { return impl_->Start(); }
int HttpServer::port() const { return impl_->port(); }
void HttpServer::Run() { impl_->Run(); }
void HttpServer::RequestStop() { impl_->RequestStop(); }

}  // namespace rovdepth::net
