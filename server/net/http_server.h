#pragma once
// The HTTP server on libwebsockets 4.1: static page files, the overlay MJPEG stream, snapshots,
// the status document and the parameter REST API, all routed from one table
// (request_route.cpp, kRoutes) and all guarded by one access check (access.h).
//
// Threads: Start, Run and the destructor belong to one thread (Run services lws there);
// RequestStop may be called from any thread. The Backend, the ParameterApi and the LayoutApi are
// only called from Run's thread.

#include <atomic>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "net/access.h"
#include "net/backend.h"
#include "net/calibration_api.h"
#include "net/layout_api.h"
#include "net/parameter_api.h"
#include "net/recording_api.h"

namespace rovdepth::net {

struct ServerOptions {
  std::string bind_address = "127.0.0.1";  // IPv4 or IPv6 literal; "0.0.0.0" / "::" = all
  int port = 8080;                         // 0 = any free port (read it back with port())
  std::filesystem::path web_root;          // the page (web/); empty = no static files
  std::filesystem::path shared_root;       // the project's shared/, read-only under /shared/
  int max_url_bytes = 2048;                // request paths (with query) longer than this get 414
  int max_header_bytes = 8192;             // lws storage for one request's headers, URL included;
                                           // a request that does not fit is dropped by lws
  int snapshot_timeout_ms = 2000;          // a snapshot waits this long for a frame newer than the
                                           // request, then answers with the latest it has (or 503)
  int stream_stall_timeout_s = 30;         // a viewer that takes no bytes of a part for this long
                                           // is dropped (while idle between frames it is never)
  int write_chunk_bytes = 64 * 1024;       // bytes handed to lws per writeable callback
  int stream_unsent_limit_bytes = 128 * 1024;  // a viewer's socket takes the next chunk only
                                               // when less than this is unsent (bounds the
                                               // kernel's queue of old frames)
  AccessOptions access;  // tokens, open reads, sessions, login limit (access.h)
  std::optional<std::string> Check() const;
};

class HttpServer {
 public:
  // `parameters` (may be nullptr: /api/v1/params* and /api/v1/presets* then answer 404) and
  // `layouts` (may be nullptr: /api/v1/layouts* answer 404), `recordings` and `calibration`
  // (likewise for /api/v1/recording and /api/v1/calibration*) must outlive the server.
  HttpServer(const ServerOptions& options, Backend& backend, ParameterApi* parameters = nullptr,
             LayoutApi* layouts = nullptr, RecordingApi* recordings = nullptr,
             CalibrationApi* calibration = nullptr);
  // Closes every connection (the backend sees SetOverlayViewers(0)); call after Run returned.
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Checks the options, creates the lws context and binds. Returns why it could not (bad
  // option, address not on this machine, port taken, ...); nullopt once listening.
  std::optional<std::string> Start();
  // The port listened on after Start (the real one for port 0); 0 before.
  int port() const;
  // Services connections in the calling thread until RequestStop (returns at once if that was
  // already requested, or if Start did not succeed).
  void Run();
  // Makes Run return within a service cycle (~ms). Thread-safe; not async-signal-safe (a signal
  // handler should set a flag that a thread turns into this call).
  void RequestStop();

  class Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace rovdepth::net
