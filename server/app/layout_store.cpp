#include "app/layout_store.h"

#include <chrono>
#include <fstream>
#include <sstream>
#include <system_error>
#include <utility>

#include "app/control_service.h"
#include "base/log.h"
#include "config/rovdepth_config.h"
#include "net/request_route.h"

namespace rovdepth::app {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kLayoutsFile = "layouts.json";
constexpr int kStateFormat = 1;

json ErrorEnvelope(int status, const std::string& code, const std::string& message) {
  return {{"error", {{"status", status}, {"code", code}, {"message", message}}}};
}

net::ApiAnswer Error(int status, const std::string& code, const std::string& message) {
  return {status, ErrorEnvelope(status, code, message)};
}

net::ApiAnswer NoLayout(const std::string& name) {
  return Error(404, "not_found", "no layout named \"" + name + "\"");
}

net::ApiAnswer NotPilot() { return Error(403, "forbidden", "saving layouts needs the pilot role"); }

// A value for a problem entry: small values as they are, big ones by their type only (a 60 KiB
// dock must not come back in the error).
json Shown(const json& value) {
  if (value.is_structured()) return value.is_object() ? "an object" : "an array";
  if (value.is_string() && value.get_ref<const std::string&>().size() > 80)
    return value.get_ref<const std::string&>().substr(0, 80) + "...";
  return value;
}

int64_t SystemUnixSeconds() {
  return std::chrono::duration_cast<std::chrono::seconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

LayoutStore::LayoutStore(fs::path state_directory, Clock clock)
    : file_(state_directory / kLayoutsFile), clock_(clock ? std::move(clock) : SystemUnixSeconds) {
  std::error_code error;
  fs::create_directories(state_directory, error);
  if (error)
    log::Warning("layouts", "cannot create the state directory ", state_directory.string(), ": ",
                 error.message(), "; layouts cannot be saved until it can be written");
  // A save that a crash interrupted leaves its temporary file (".layouts.json.tmp-XXXXXX"):
  // never the state, so it goes.
  const std::string prefix = "." + std::string(kLayoutsFile) + ".tmp-";
  for (const fs::directory_entry& entry : fs::directory_iterator(state_directory, error))
    if (entry.path().filename().string().rfind(prefix, 0) == 0) fs::remove(entry.path(), error);
  Load();
}

json LayoutStore::Problems(const json& document) {
  json problems = json::array();
  if (!document.is_object()) {
    problems.push_back({{"path", ""},
                        {"value", Shown(document)},
                        {"expected", "an object {\"version\": 1, \"dock\": {...}}"}});
    return problems;
  }
  const auto version = document.find("version");
  if (version == document.end())
    problems.push_back({{"path", "/version"}, {"expected", "1 (the layout format), missing"}});
  else if (!(version->is_number_integer() && version->get<int64_t>() == kDocumentVersion))
    problems.push_back({{"path", "/version"},
                        {"value", Shown(*version)},
                        {"expected", "1 (the only layout format this server knows)"}});
  const auto dock = document.find("dock");
  if (dock == document.end())
    problems.push_back(
        {{"path", "/dock"}, {"expected", "an object (dockview's toJSON()), missing"}});
  else if (!dock->is_object())
    problems.push_back({{"path", "/dock"},
                        {"value", Shown(*dock)},
                        {"expected", "an object (dockview's toJSON())"}});
  for (const auto& [key, value] : document.items())
    if (key != "version" && key != "dock")
      problems.push_back({{"path", "/" + key.substr(0, 80)},
                          {"value", Shown(value)},
                          {"expected", "no other key than version and dock"}});
  return problems;
}

json LayoutStore::Layouts() {
  json list = json::array();
  for (const auto& [name, layout] : layouts_)
    list.push_back({{"name", name}, {"saved_unix_s", layout.saved_unix_s}});
  return {{"layouts", list}};
}

net::ApiAnswer LayoutStore::GetLayout(const std::string& name) {
  const auto it = layouts_.find(name);
  if (it == layouts_.end()) return NoLayout(name);
  return {200, it->second.document};
}

net::ApiAnswer LayoutStore::PutLayout(const std::string& name, const json& document,
                                      net::Role role) {
  if (role != net::Role::kPilot) return NotPilot();
  if (!net::IsPresetName(name)) return NoLayout(name);
  const json problems = Problems(document);
  if (!problems.empty()) {
    const json& first = problems.front();
    net::ApiAnswer answer =
        Error(422, "invalid_layout",
              "the layout was not saved: " +
                  (first["path"].get<std::string>().empty() ? std::string("the document")
                                                            : first["path"].get<std::string>()) +
                  ": expected " + first["expected"].get<std::string>());
    answer.body["error"]["problems"] = problems;
    return answer;
  }
  const size_t bytes = document.dump(-1, ' ', false, json::error_handler_t::replace).size();
  if (bytes > kMaxDocumentBytes)
    return Error(413, "layout_too_large",
                 "the layout was not saved: it has " + std::to_string(bytes) +
                     " bytes as compact JSON, the limit is " + std::to_string(kMaxDocumentBytes));
  const bool is_new = !layouts_.contains(name);
  if (is_new && layouts_.size() >= kMaxLayouts)
    return Error(409, "too_many_layouts",
                 "the layout was not saved: " + std::to_string(kMaxLayouts) +
                     " layouts are kept, the most there may be; delete one first (saving over an "
                     "existing name still works)");
  const std::map<std::string, Layout> previous = layouts_;
  Layout& layout = layouts_[name];
  layout.saved_unix_s = clock_();
  layout.document = document;
  if (auto why = Save()) {
    layouts_ = previous;
    return Error(500, "state_not_saved", "the layout was not saved: " + *why);
  }
  log::Info("layouts", "layout \"", name, "\" ", is_new ? "created" : "replaced", " by the ",
            net::RoleName(role), " (", bytes, " bytes)");
  return {is_new ? 201 : 200, {{"name", name}, {"saved_unix_s", layout.saved_unix_s}}};
}

net::ApiAnswer LayoutStore::DeleteLayout(const std::string& name, net::Role role) {
  if (role != net::Role::kPilot) return NotPilot();
  const auto it = layouts_.find(name);
  if (it == layouts_.end()) return NoLayout(name);
  Layout removed = std::move(it->second);
  layouts_.erase(it);
  if (auto why = Save()) {
    layouts_.emplace(name, std::move(removed));
    return Error(500, "state_not_saved", "the layout was not deleted: " + *why);
  }
  log::Info("layouts", "layout \"", name, "\" deleted by the ", net::RoleName(role));
  return {204, nullptr};
}

void LayoutStore::Load() {
  std::error_code error;
  if (!fs::exists(file_, error)) return;
  std::string why;
  json state;
  std::ifstream in(file_, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in || in.bad()) {
    why = "cannot read it";
  } else {
    try {
      state = json::parse(text.str());
    } catch (const json::exception& parse_error) {
      why = std::string("not JSON: ") + parse_error.what();
    }
  }
  std::map<std::string, Layout> loaded;
  if (why.empty()) {
    const bool shaped = state.is_object() && state.value("format", 0) == kStateFormat &&
                        state.contains("layouts") && state.at("layouts").is_array();
    if (!shaped)
      why = "expected {\"format\": 1, \"layouts\": [{\"name\", \"saved_unix_s\", \"document\"}]}";
  }
  if (why.empty()) {
    for (const json& entry : state.at("layouts")) {
      const bool ok = entry.is_object() && entry.contains("name") && entry.at("name").is_string() &&
                      net::IsPresetName(entry.at("name").get<std::string>()) &&
                      entry.contains("saved_unix_s") &&
                      entry.at("saved_unix_s").is_number_integer() && entry.contains("document") &&
                      Problems(entry.at("document")).empty();
      if (!ok) {
        why =
            "layout " + std::to_string(loaded.size()) +
            " is not {\"name\", \"saved_unix_s\", \"document\": {\"version\": 1, \"dock\": {...}}}";
        break;
      }
      loaded[entry.at("name").get<std::string>()] = {entry.at("saved_unix_s").get<int64_t>(),
                                                     entry.at("document")};
    }
    if (why.empty() && loaded.size() > kMaxLayouts)
      why = std::to_string(loaded.size()) + " layouts, more than the " +
            std::to_string(kMaxLayouts) + " kept";
  }
  if (!why.empty()) {
    const MovedAside moved = MoveStateFileAside(file_, clock_());
    if (moved.to)
      log::Warning("layouts", file_.string(), " refused: ", why, "; moved aside to ",
                   moved.to->string(), ", starting without layouts");
    else
      log::Error("layouts", file_.string(), " refused: ", why, "; cannot move it aside (",
                 moved.error, "); starting without layouts");
    return;
  }
  layouts_ = std::move(loaded);
  log::Info("layouts", "restored ", layouts_.size(), " layouts from ", file_.string());
}

std::optional<std::string> LayoutStore::Save() const {
  json list = json::array();
  for (const auto& [name, layout] : layouts_)
    list.push_back(
        {{"name", name}, {"saved_unix_s", layout.saved_unix_s}, {"document", layout.document}});
  return config::SaveConfigAtomically(file_, {{"format", kStateFormat}, {"layouts", list}});
}

}  // namespace rovdepth::app
