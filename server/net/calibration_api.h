#pragma once
// The net module's view of calibration in the running server (issue 11 §4): GET
// /api/v1/calibration tells what the detector sees, the coverage, the captured views, the run and
// its result; POST /api/v1/calibration/{action} captures, switches automatic capture, runs, drops
// a view, applies the result to the running rig or saves it to the config (pilot only). The app
// side does the work (app/calibration_service.h). Called from the lws service thread only; each
// call returns within milliseconds but capture, which writes the pair as two PNGs (tens of ms).

#include <string>

#include <nlohmann/json.hpp>

#include "net/parameter_api.h"

namespace rovdepth::net {

// The server has already checked the method, the role (POST needs Role::kPilot, checked here
// again), the content type, the size and that the body is JSON; `action` is one path segment of
// [A-Za-z0-9._-] (an unknown one is answered 404 here).
class CalibrationApi {
 public:
  virtual ~CalibrationApi() = default;
  virtual nlohmann::json Calibration() = 0;
  virtual ApiAnswer Control(const std::string& action, const nlohmann::json& body, Role role) = 0;
};

}  // namespace rovdepth::net
