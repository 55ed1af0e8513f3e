#pragma once
// The net module's view of the saved dashboard layouts: the REST routes /api/v1/layouts* call
// it (shared/openapi.json, shared/layout.schema.json). The app side keeps them in the state
// directory (app/layout_store.h). Called from the lws service thread only.

#include <nlohmann/json.hpp>
#include <string>

#include "net/parameter_api.h"

namespace rovdepth::net {

// The server has already checked the method, the role (PUT and DELETE need Role::kPilot, but
// the store checks it again), the content type, the body's size (64 KiB) and that it is JSON,
// and the name: 1-64 characters of [A-Za-z0-9._-] (404 otherwise).
class LayoutApi {
 public:
  virtual ~LayoutApi() = default;

  // GET /api/v1/layouts: {"layouts": [{"name", "saved_unix_s"}]}, by name.
  virtual nlohmann::json Layouts() = 0;
  // GET /api/v1/layouts/{name}: the document as saved; 404 when there is none.
  virtual ApiAnswer GetLayout(const std::string& name) = 0;
  // PUT: the document {"version": 1, "dock": {...}} (dock opaque); 201 new / 200 replaced with
  // {"name", "saved_unix_s"}; 422 naming what is wrong; 409 when the store is full.
  virtual ApiAnswer PutLayout(const std::string& name, const nlohmann::json& document,
                              Role role) = 0;
  // DELETE: 204; 404 when there is none.
  virtual ApiAnswer DeleteLayout(const std::string& name, Role role) = 0;
};

}  // namespace rovdepth::net
