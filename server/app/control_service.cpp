#include "app/control_service.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <exception>
#include <fstream>
#include <set>
#include <sstream>
#include <system_error>

#include "base/log.h"
#include "config/parameter_registry.h"

namespace rovdepth::app {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

constexpr const char* kParamsFile = "params.json";
constexpr const char* kPresetsFile = "presets.json";
constexpr const char* kHistoryFile = "history.json";
constexpr int kStateFormat = 1;

// One changed value of the params document: pointer, old and new (null when absent).
struct Change {
  std::string path;
  json old_value, new_value;
};

// Every value that differs between `from` and `to`; objects are compared key by key, anything
// else (arrays included) whole.
void CollectChanges(const json& from, const json& to, const std::string& pointer,
                    std::vector<Change>& out) {
  if (from.is_object() && to.is_object()) {
    std::set<std::string> keys;
    for (const auto& [key, value] : from.items()) keys.insert(key);
    for (const auto& [key, value] : to.items()) keys.insert(key);
    for (const std::string& key : keys) {
      const auto old_value = from.find(key);
      const auto new_value = to.find(key);
      const std::string child = config::JsonPointerAppend(pointer, key);
      if (old_value == from.end()) {
        out.push_back({child, json(), *new_value});
      } else if (new_value == to.end()) {
        out.push_back({child, *old_value, json()});
      } else {
        CollectChanges(*old_value, *new_value, child, out);
      }
    }
  } else if (from != to) {
    out.push_back({pointer, from, to});
  }
}

std::vector<Change> Changes(const json& from, const json& to) {
  std::vector<Change> changes;
  CollectChanges(from, to, "", changes);
  return changes;
}

// The pointers a merge patch sets (its leaves; a null, which removes, counts as one).
void CollectPatchLeaves(const json& patch, const std::string& pointer,
                        std::vector<std::string>& out) {
  if (!patch.is_object()) {
    out.push_back(pointer);
    return;
  }
  for (const auto& [key, value] : patch.items()) {
    CollectPatchLeaves(value, config::JsonPointerAppend(pointer, key), out);
  }
}

json ValueAt(const json& document, const std::string& pointer) {
  try {
    const json::json_pointer place(pointer);
    return document.contains(place) ? document.at(place) : json();
  } catch (const json::exception&) {
    return json();
  }
}

// `inner` is `outer` or inside it.
bool Within(const std::string& inner, const std::string& outer) {
  return inner == outer || outer.empty() ||
         (inner.size() > outer.size() && inner.compare(0, outer.size(), outer) == 0 &&
          inner[outer.size()] == '/');
}

json ErrorBody(int status, const std::string& code, const std::string& message) {
  return {{"error", {{"status", status}, {"code", code}, {"message", message}}}};
}

net::ApiAnswer Error(int status, const std::string& code, const std::string& message) {
  return {status, ErrorBody(status, code, message)};
}

net::ApiAnswer NotPilot() {
  return Error(403, "forbidden", "changing parameters and presets needs the pilot role");
}

net::ApiAnswer NoPreset(const std::string& name) {
  return Error(404, "not_found", "no preset named \"" + name + "\"");
}

std::optional<std::string> ReadFile(const fs::path& file, std::string& text) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return "cannot open it";
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) return "cannot read it";
  text = buffer.str();
  return std::nullopt;
}

// The presets shipped for the synthetic dive: the water conditions it renders (issue 8 §2,
// "e.g. clear water and turbid"). Saved at the first start, then the user's to change.
json BuiltInPresets() {
  return {
      {"clear-water",
       {{"source", {{"haze", 0.15}, {"noise_sigma_dn", 1.0}, {"marine_snow", false}}}}},
      {"turbid", {{"source", {{"haze", 0.9}, {"noise_sigma_dn", 4.0}, {"marine_snow", true}}}}},
  };
}

bool ValidPresetName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  return std::all_of(name.begin(), name.end(), [](char c) {
    return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' ||
           c == '_' || c == '-';
  });
}

}  // namespace

json MergePatch(json target, const json& patch) {
  // nlohmann's merge_patch is RFC 7396 §2 as written (tested against its appendix A).
  target.merge_patch(patch);
  return target;
}

json MergeDiff(const json& from, const json& to) {
  if (!from.is_object() || !to.is_object()) return to;
  json patch = json::object();
  for (const auto& [key, value] : from.items()) {
    if (!to.contains(key)) patch[key] = nullptr;
  }
  for (const auto& [key, value] : to.items()) {
    const auto old_value = from.find(key);
    if (old_value == from.end()) {
      patch[key] = value;
    } else if (*old_value != value) {
      patch[key] = MergeDiff(*old_value, value);
    }
  }
  return patch;
}

struct ControlService::Candidate {
  json accepted;  // the new params document
  config::RovdepthConfig accepted_config;
  config::RovdepthConfig running;  // what the rig runs (restart values as started)
  bool running_changed = false;
  std::vector<Change> changes;  // against the accepted document
};

ControlService::ControlService(config::RovdepthConfig file_config, ApplyFunction apply, Clock clock)
    : file_config_(std::move(file_config)),
      file_document_(config::ToJson(file_config_)),
      state_directory_(file_config_.state.directory),
      apply_(std::move(apply)),
      clock_(clock ? std::move(clock) : Clock([] {
        return static_cast<int64_t>(std::chrono::duration_cast<std::chrono::seconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
      })),
      accepted_document_(file_document_),
      started_document_(file_document_),
      running_(file_config_) {
  std::error_code error;
  fs::create_directories(state_directory_, error);
  if (error) {
    log::Warning("params", "cannot create the state directory ", state_directory_.string(), ": ",
                 error.message(), "; parameter changes are refused until it can be written");
  }
  // Temporary files of saves that a crash interrupted (SaveConfigAtomically names them
  // ".NAME.tmp-XXXXXX"): never the state, so they go.
  for (const char* name : {kParamsFile, kPresetsFile, kHistoryFile}) {
    const std::string prefix = "." + std::string(name) + ".tmp-";
    for (const fs::directory_entry& entry : fs::directory_iterator(state_directory_, error)) {
      if (entry.path().filename().string().rfind(prefix, 0) == 0) fs::remove(entry.path(), error);
    }
  }
  std::lock_guard lock(mutex_);
  RestoreParams();
  LoadPresets();
  LoadHistory();
}

config::RovdepthConfig ControlService::current() const {
  std::lock_guard lock(mutex_);
  return running_;
}

uint64_t ControlService::revision() const {
  std::lock_guard lock(mutex_);
  return revision_;
}

void ControlService::SetChangeListener(std::function<void(const json& event)> listener) {
  std::lock_guard lock(mutex_);
  listener_ = std::move(listener);
}

void ControlService::AdoptCalibration(const camera::StereoRig& rig) {
  std::lock_guard lock(mutex_);
  config::RovdepthConfig calibrated = running_;
  calibrated.rig = rig;
  const json rig_json = config::ToJson(calibrated).at("rig");
  for (json* document : {&accepted_document_, &started_document_, &file_document_}) {
    for (const char* key : {"left", "right", "right_from_left"})
      (*document)["rig"][key] = rig_json.at(key);
  }
  running_.rig.left = rig.left;
  running_.rig.right = rig.right;
  running_.rig.right_from_left = rig.right_from_left;
}

json ControlService::Params() {
  std::lock_guard lock(mutex_);
  return accepted_document_;
}

// The schema of the document Params() serves (and PATCH changes): its source and joints are
// written as the branches its "type"s select.
json ControlService::ParamsSchema() {
  std::lock_guard lock(mutex_);
  return config::ParamsSchema(accepted_document_);
}

json ControlService::ParamsHistory() {
  std::lock_guard lock(mutex_);
  return {{"changes", history_}};
}

json ControlService::Presets() {
  std::lock_guard lock(mutex_);
  json list = json::array();
  for (const auto& [name, patch] : presets_.items())
    list.push_back({{"name", name}, {"patch", patch}});
  return {{"presets", list}};
}

nlohmann::json ControlService::ProblemsJson(const std::vector<Problem>& problems) {
  json list = json::array();
  for (const Problem& problem : problems)
    list.push_back(
        {{"path", problem.path}, {"value", problem.value}, {"expected", problem.expected}});
  return list;
}

std::vector<ControlService::Problem> ControlService::Evaluate(const json& patch,
                                                              Candidate& candidate) const {
  std::vector<Problem> problems;
  if (!patch.is_object()) {
    problems.push_back(
        {"", patch, "a JSON object: an RFC 7396 merge patch of the params document"});
    return problems;
  }
  json target = accepted_document_;
  // A new ELAS preset starts from its own values: the fields the same patch does not set are
  // dropped, so that binding takes them from the preset (else every field, written out in the
  // document, would override it and the preset would change nothing).
  const json new_preset = ValueAt(patch, "/matcher/elas/preset");
  if (new_preset.is_string() && new_preset != ValueAt(target, "/matcher/elas/preset") &&
      target.contains(json::json_pointer("/matcher/elas"))) {
    json& elas = target.at(json::json_pointer("/matcher/elas"));
    const json& patched_elas = patch.at(json::json_pointer("/matcher/elas"));
    for (auto field = elas.begin(); field != elas.end();) {
      field = field.key() != "preset" && !patched_elas.contains(field.key()) ? elas.erase(field)
                                                                             : std::next(field);
    }
  }
  const json merged = MergePatch(target, patch);
  std::vector<std::string> touched;
  CollectPatchLeaves(patch, "", touched);

  // Every schema violation: unknown keys, types, ranges, enums.
  std::vector<std::string> flagged;
  for (const config::SchemaViolation& violation : config::ConfigSchema().Validate(merged)) {
    flagged.push_back(violation.instance_path);
    problems.push_back(
        {violation.instance_path, ValueAt(merged, violation.instance_path), violation.expected});
  }
  // Read-only: anything changed that is not a parameter (and not already named).
  for (const Change& change : Changes(accepted_document_, merged)) {
    // The running document's branches: /source/fps of the dive is not the cameras' one.
    if (config::FindParameter(change.path, accepted_document_) != nullptr) continue;
    const bool named = std::any_of(flagged.begin(), flagged.end(), [&](const std::string& path) {
      return Within(change.path, path) || Within(path, change.path);
    });
    if (named) continue;
    problems.push_back({change.path, change.new_value,
                        "read-only: not a parameter that may be changed while the server runs "
                        "(see x-effect in GET /api/v1/params/schema); unchanged: " +
                            change.old_value.dump()});
  }
  // Cross-field rules of the registry, each named.
  for (const config::RuleViolation& violation : config::CheckRules(merged, touched)) {
    if (std::find(flagged.begin(), flagged.end(), violation.path) != flagged.end()) continue;
    problems.push_back({violation.path, ValueAt(merged, violation.path), violation.expected});
  }
  if (!problems.empty()) return problems;

  // Everything else binding refuses (the modules' Check()s), named by the pointer it gives.
  const auto bind = [&](const json& document,
                        std::optional<config::RovdepthConfig>& bound) -> bool {
    config::LoadResult loaded = config::ConfigFromJson(document, file_config_.file);
    if (loaded.ok()) {
      bound = std::move(loaded.config);
      bound->arm_reference = file_config_.arm_reference;
      bound->arm.file = file_config_.arm.file;
      return true;
    }
    std::string message = loaded.error;
    const std::string prefix = file_config_.file.string() + ": ";
    if (message.compare(0, prefix.size(), prefix) == 0) message = message.substr(prefix.size());
    // "/rig/left/cx_px = 641.2: expected ..." or "/overlay: overlay.max_distance_mm = ...".
    std::string path;
    if (!message.empty() && message[0] == '/') {
      path = message.substr(0, message.find_first_of(": "));
    }
    std::string expected = message;
    if (const size_t at = message.find(": expected "); at != std::string::npos) {
      expected = message.substr(at + 11);
    } else if (!path.empty() && message.compare(path.size(), 2, ": ") == 0) {
      expected = message.substr(path.size() + 2);
    }
    problems.push_back({path, ValueAt(document, path), expected});
    return false;
  };
  std::optional<config::RovdepthConfig> accepted;
  if (!bind(merged, accepted)) return problems;
  // What runs: restart parameters keep the values the server started with.
  json running_document = merged;
  for (const config::Parameter* parameter : config::ParametersOf(started_document_)) {
    if (parameter->effect != config::Effect::kRestart) continue;
    const json::json_pointer place{std::string(parameter->path)};
    if (started_document_.contains(place)) running_document[place] = started_document_.at(place);
  }
  std::optional<config::RovdepthConfig> running;
  if (!bind(running_document, running)) return problems;

  candidate.accepted = config::ToJson(*accepted);
  candidate.accepted_config = std::move(*accepted);
  candidate.changes = Changes(accepted_document_, candidate.accepted);
  candidate.running_changed = config::ToJson(*running) != config::ToJson(running_);
  candidate.running = std::move(*running);
  return problems;
}

json ControlService::RestartPending() const {
  json pending = json::array();
  for (const config::Parameter* parameter : config::ParametersOf(started_document_)) {
    if (parameter->effect != config::Effect::kRestart) continue;
    const std::string path(parameter->path);
    if (ValueAt(accepted_document_, path) != ValueAt(started_document_, path)) {
      pending.push_back(path);
    }
  }
  return pending;
}

std::string ControlService::NowText() const {
  const std::time_t now = static_cast<std::time_t>(clock_());
  std::tm utc{};
  gmtime_r(&now, &utc);
  char text[32];
  std::strftime(text, sizeof text, "%Y-%m-%dT%H:%M:%SZ", &utc);
  return text;
}

net::ApiAnswer ControlService::PatchParams(const json& merge_patch, net::Role role) {
  if (role != net::Role::kPilot) return NotPilot();
  return Commit(merge_patch, role, "patch");
}

net::ApiAnswer ControlService::Commit(const json& patch, net::Role role,
                                      const std::string& source) {
  json event;
  std::function<void(const json&)> listener;
  net::ApiAnswer answer;
  {
    std::lock_guard lock(mutex_);
    Candidate candidate;
    const std::vector<Problem> problems = Evaluate(patch, candidate);
    if (!problems.empty()) {
      const json list = ProblemsJson(problems);
      std::string message = "nothing was changed: " + problems.front().path + ": expected " +
                            problems.front().expected;
      if (problems.size() > 1) {
        message += " (and " + std::to_string(problems.size() - 1) + " more problems)";
      }
      answer = {422, ErrorBody(422, "invalid_params", message)};
      answer.body["error"]["problems"] = list;
      return answer;
    }
    json changed = json::array();
    for (const Change& change : candidate.changes) changed.push_back(change.path);
    if (candidate.changes.empty()) {
      return {200,
              {{"params", accepted_document_},
               {"applies_from_frame", nullptr},
               {"changed", changed},
               {"restart_required", RestartPending()}}};
    }
    // Saved first: a change that cannot be kept is not made.
    const json previous_document = accepted_document_;
    accepted_document_ = candidate.accepted;
    ++revision_;
    if (auto why = SaveParams()) {
      accepted_document_ = previous_document;
      --revision_;
      log::Error("params", "cannot save ", (state_directory_ / kParamsFile).string(), ": ", *why);
      return Error(
          500, "state_not_saved",
          "the change was not made: cannot save it in " + state_directory_.string() + ": " + *why);
    }
    json applies_from_frame = nullptr;
    if (candidate.running_changed) {
      try {
        applies_from_frame = apply_(candidate.running);
      } catch (const std::exception& error) {
        accepted_document_ = previous_document;
        --revision_;
        if (auto why = SaveParams()) log::Error("params", "cannot restore params.json: ", *why);
        log::Error("params", "applying a change failed: ", error.what());
        return Error(500, "apply_failed",
                     std::string("the change was not made: the rig refused it: ") + error.what());
      }
      running_ = std::move(candidate.running);
    }

    json entry_changes = json::array();
    for (const Change& change : candidate.changes) {
      entry_changes.push_back(
          {{"path", change.path}, {"old", change.old_value}, {"new", change.new_value}});
    }
    history_.push_back({{"time", NowText()},
                        {"role", net::RoleName(role)},
                        {"source", source},
                        {"changes", entry_changes}});
    if (history_.size() > kHistoryLength) {
      history_.erase(history_.begin(), history_.begin() + static_cast<std::ptrdiff_t>(
                                                              history_.size() - kHistoryLength));
    }
    if (auto why = SaveHistory()) log::Error("params", "cannot save the history: ", *why);
    log::Info("params", "revision ", revision_, " (", source, ", ", net::RoleName(role),
              "): ", changed.dump());

    answer = {200,
              {{"params", accepted_document_},
               {"applies_from_frame", applies_from_frame},
               {"changed", changed},
               {"restart_required", RestartPending()}}};
    event = {{"type", "params"},
             {"revision", revision_},
             {"applies_from_frame", applies_from_frame},
             {"changed", changed},
             {"params", accepted_document_}};
    listener = listener_;
  }
  if (listener) listener(event);
  return answer;
}

net::ApiAnswer ControlService::GetPreset(const std::string& name) {
  std::lock_guard lock(mutex_);
  if (!presets_.contains(name)) return NoPreset(name);
  return {200, {{"name", name}, {"patch", presets_.at(name)}}};
}

net::ApiAnswer ControlService::PutPreset(const std::string& name, const json& patch,
                                         net::Role role) {
  if (role != net::Role::kPilot) return NotPilot();
  if (!ValidPresetName(name)) return NoPreset(name);
  std::lock_guard lock(mutex_);
  Candidate candidate;
  const std::vector<Problem> problems = Evaluate(patch, candidate);
  if (!problems.empty()) {
    const json list = ProblemsJson(problems);
    net::ApiAnswer answer{422, ErrorBody(422, "invalid_params",
                                         "the preset was not saved: " + problems.front().path +
                                             ": expected " + problems.front().expected)};
    answer.body["error"]["problems"] = list;
    return answer;
  }
  const json previous = presets_;
  const bool is_new = !presets_.contains(name);
  presets_[name] = patch;
  if (auto why = SavePresets()) {
    presets_ = previous;
    return Error(500, "state_not_saved", "the preset was not saved: " + *why);
  }
  log::Info("params", "preset \"", name, "\" ", is_new ? "created" : "replaced", " by the ",
            net::RoleName(role));
  return {is_new ? 201 : 200, {{"name", name}, {"patch", patch}}};
}

net::ApiAnswer ControlService::DeletePreset(const std::string& name, net::Role role) {
  if (role != net::Role::kPilot) return NotPilot();
  std::lock_guard lock(mutex_);
  if (!presets_.contains(name)) return NoPreset(name);
  const json previous = presets_;
  presets_.erase(name);
  if (auto why = SavePresets()) {
    presets_ = previous;
    return Error(500, "state_not_saved", "the preset was not deleted: " + *why);
  }
  log::Info("params", "preset \"", name, "\" deleted by the ", net::RoleName(role));
  return {204, nullptr};
}

net::ApiAnswer ControlService::ApplyPreset(const std::string& name, net::Role role) {
  if (role != net::Role::kPilot) return NotPilot();
  json patch;
  {
    std::lock_guard lock(mutex_);
    if (!presets_.contains(name)) return NoPreset(name);
    patch = presets_.at(name);
  }
  return Commit(patch, role, "preset " + name);
}

// ---------------------------------------------------------------------------------------------
// The state files.

MovedAside MoveStateFileAside(const fs::path& file, int64_t unix_s) {
  fs::path aside = file;
  aside += ".corrupt-" + std::to_string(unix_s);
  for (int n = 2; fs::exists(aside); ++n) {
    aside = file;
    aside += ".corrupt-" + std::to_string(unix_s) + "-" + std::to_string(n);
  }
  std::error_code error;
  fs::rename(file, aside, error);
  if (error) return {std::nullopt, error.message()};
  return {aside, {}};
}

void ControlService::MoveAside(const fs::path& file, const std::string& why) const {
  const MovedAside moved = MoveStateFileAside(file, clock_());
  if (!moved.to) {
    log::Error("params", file.string(), " refused: ", why, "; cannot move it aside (", moved.error,
               "); using the config's values");
    return;
  }
  log::Warning("params", file.string(), " refused: ", why, "; moved aside to ", moved.to->string(),
               ", using the config's values");
}

void ControlService::RestoreParams() {
  const fs::path file = state_directory_ / kParamsFile;
  if (!fs::exists(file)) return;
  std::string text;
  if (auto why = ReadFile(file, text)) {
    MoveAside(file, *why);
    return;
  }
  json state;
  try {
    state = json::parse(text);
  } catch (const json::exception& error) {
    MoveAside(file, std::string("not JSON: ") + error.what());
    return;
  }
  if (!state.is_object() || state.value("format", 0) != kStateFormat || !state.contains("patch") ||
      !state.at("patch").is_object() || !state.contains("revision") ||
      !state.at("revision").is_number_unsigned()) {
    MoveAside(file, "expected {\"format\": 1, \"revision\": N, \"patch\": {...}}");
    return;
  }
  Candidate candidate;
  const std::vector<Problem> problems = Evaluate(state.at("patch"), candidate);
  if (!problems.empty()) {
    std::string why = "it does not fit " + file_config_.file.string() + ":";
    for (const Problem& problem : problems) {
      why += " " + problem.path + " = " + problem.value.dump() + ": expected " + problem.expected +
             ";";
    }
    MoveAside(file, why);
    return;
  }
  accepted_document_ = candidate.accepted;
  started_document_ = candidate.accepted;  // a new start: restart parameters take effect now
  running_ = std::move(candidate.accepted_config);
  revision_ = state.at("revision").get<uint64_t>();
  json paths = json::array();
  for (const Change& change : candidate.changes) paths.push_back(change.path);
  log::Info("params", "restored ", candidate.changes.size(), " changed parameters (revision ",
            revision_, ") from ", file.string(), ": ", paths.dump());
}

std::optional<std::string> ControlService::SaveParams() const {
  return config::SaveConfigAtomically(state_directory_ / kParamsFile,
                                      {{"format", kStateFormat},
                                       {"config", file_config_.file.string()},
                                       {"revision", revision_},
                                       {"patch", MergeDiff(file_document_, accepted_document_)}});
}

void ControlService::LoadPresets() {
  const fs::path file = state_directory_ / kPresetsFile;
  const auto use_built_ins = [&] {
    presets_ = BuiltInPresets();
    if (auto why = SavePresets()) log::Warning("params", "cannot save ", file.string(), ": ", *why);
  };
  if (!fs::exists(file)) {
    use_built_ins();
    return;
  }
  std::string text;
  json state;
  std::string why;
  if (auto unreadable = ReadFile(file, text)) {
    why = *unreadable;
  } else {
    try {
      state = json::parse(text);
      const bool shaped =
          state.is_object() && state.contains("presets") && state.at("presets").is_array() &&
          std::all_of(state.at("presets").begin(), state.at("presets").end(),
                      [](const json& preset) {
                        return preset.is_object() && preset.contains("name") &&
                               preset.at("name").is_string() &&
                               ValidPresetName(preset.at("name").get<std::string>()) &&
                               preset.contains("patch") && preset.at("patch").is_object();
                      });
      if (!shaped) why = "expected {\"presets\": [{\"name\": NAME, \"patch\": {...}}]}";
    } catch (const json::exception& error) {
      why = std::string("not JSON: ") + error.what();
    }
  }
  if (!why.empty()) {
    MoveAside(file, why);
    use_built_ins();
    return;
  }
  presets_ = json::object();
  for (const json& preset : state.at("presets"))
    presets_[preset.at("name").get<std::string>()] = preset.at("patch");
}

std::optional<std::string> ControlService::SavePresets() const {
  json list = json::array();
  for (const auto& [name, patch] : presets_.items())
    list.push_back({{"name", name}, {"patch", patch}});
  return config::SaveConfigAtomically(state_directory_ / kPresetsFile, {{"presets", list}});
}

void ControlService::LoadHistory() {
  const fs::path file = state_directory_ / kHistoryFile;
  if (!fs::exists(file)) return;
  std::string text;
  if (auto why = ReadFile(file, text)) {
    MoveAside(file, *why);
    return;
  }
  try {
    const json state = json::parse(text);
    const bool shaped =
        state.is_object() && state.contains("changes") && state.at("changes").is_array() &&
        std::all_of(state.at("changes").begin(), state.at("changes").end(), [](const json& entry) {
          return entry.is_object() && entry.contains("time") && entry.contains("changes") &&
                 entry.at("changes").is_array();
        });
    if (!shaped) {
      MoveAside(file, "expected {\"changes\": [{\"time\", \"role\", \"source\", \"changes\"}]}");
      return;
    }
    history_.assign(state.at("changes").begin(), state.at("changes").end());
    if (history_.size() > kHistoryLength) {
      history_.erase(history_.begin(), history_.begin() + static_cast<std::ptrdiff_t>(
                                                              history_.size() - kHistoryLength));
    }
  } catch (const json::exception& error) {
    MoveAside(file, std::string("not JSON: ") + error.what());
  }
}

std::optional<std::string> ControlService::SaveHistory() const {
  return config::SaveConfigAtomically(state_directory_ / kHistoryFile, {{"changes", history_}});
}

}  // namespace rovdepth::app
