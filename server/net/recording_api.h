#pragma once
// The net module's view of recording (issue 9 §4): GET /api/v1/recording tells whether one runs
// and how far it got; POST starts or stops one (pilot only). The app side writes the recording
// (app/recorder.h). Called from the lws service thread only; each call returns within
// milliseconds (the frames are written by the recording's own thread).

#include <nlohmann/json.hpp>

#include "net/parameter_api.h"

namespace rovdepth::net {

// The server has already checked the method, the role (POST needs Role::kPilot), the content
// type, the size and that the body is JSON.
class RecordingApi {
 public:
  virtual ~RecordingApi() = default;
  // GET: {"recording": bool, "current": progress | null, "last": progress | null}.
  virtual nlohmann::json Recording() = 0;
  // POST {"action": "start", "name"?: "dive-3"} or {"action": "stop"}: 201 started (with the
  // progress and its folder), 200 stopped (the final progress), 409 already recording / not
  // recording, 422 naming what is wrong with the body, 507 when the disk is too full to start.
  virtual ApiAnswer Control(const nlohmann::json& body, Role role) = 0;
};

}  // namespace rovdepth::net
