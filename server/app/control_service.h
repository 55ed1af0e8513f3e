#pragma once
// The live parameters behind the REST routes (issue 8 §2): net::ParameterApi over the parameter
// registry (config/parameter_registry.h). A change is an RFC 7396 merge patch of the params
// document (the effective config, arm inline), validated as a whole and applied all or nothing;
// accepted changes are handed to the rig through an injected function and saved in the state
// directory, with the presets and the history of changes:
//
//   params.json   the accepted changes, as a merge patch of the config file's values (so an
//                 edit of the config file still shows wherever no change overrides it)
//   presets.json  the named presets, each a merge patch
//   history.json  the last kHistoryLength changes
//
// Each is written atomically (config::SaveConfigAtomically). At construction params.json is
// restored, with a log line; one that is not JSON, does not fit the config (an unknown or
// read-only key after an upgrade, a value out of range) is refused with a message naming it,
// moved aside as params.json.corrupt-UNIXTIME, and the config's values are used.
//
// Restart parameters (x-effect "restart") are accepted and saved but the running server keeps
// the value it started with: they are listed in "restart_required" until a restart (or a change
// back). Params() shows the accepted values, restart ones included.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "config/rovdepth_config.h"
#include "net/parameter_api.h"

namespace rovdepth::app {

// RFC 7396: `patch` applied to `target` (objects merged key by key, null removes a key,
// anything else replaces).
nlohmann::json MergePatch(nlohmann::json target, const nlohmann::json& patch);
// The merge patch that turns `from` into `to` (MergePatch(from, MergeDiff(from, to)) == to).
// Arrays and values are compared whole. Precondition: `to` holds no null (RFC 7396 cannot set
// one).
nlohmann::json MergeDiff(const nlohmann::json& from, const nlohmann::json& to);

// Moves a state file that cannot be used to FILE.corrupt-UNIXTIME (-2, -3 ... when taken), so
// that it is kept for a person to look at and never read again. Returns where it went, or why
// it could not be moved.
struct MovedAside {
  std::optional<std::filesystem::path> to;
  std::string error;
};
MovedAside MoveStateFileAside(const std::filesystem::path& file, int64_t unix_s);

class ControlService final : public net::ParameterApi {
 public:
  // Hands a validated configuration to the running rig; returns the sequence of the first frame
  // that uses it. Called with the service's lock held, so it must not call back into it.
  using ApplyFunction = std::function<uint64_t(const config::RovdepthConfig& next)>;
  using Clock = std::function<int64_t()>;  // Unix time [s]
  static constexpr size_t kHistoryLength = 200;

  // `file_config`: the configuration as loaded from its file, with config::ResolveStatePaths
  // done (its state.directory is where the files are kept; created if missing). Restores
  // params.json: current() is then the configuration to build the rig from. `apply` is only
  // called by a change (never here). Presets: at the first start (no presets.json) two
  // examples for the synthetic dive are saved, "clear-water" and "turbid".
  ControlService(config::RovdepthConfig file_config, ApplyFunction apply, Clock clock = {});

  // The running configuration (restart parameters at the values the server started with).
  config::RovdepthConfig current() const;
  uint64_t revision() const;  // accepted changes so far, saved across restarts
  const std::filesystem::path& state_directory() const { return state_directory_; }

  // Called after every accepted change, with the lock released:
  // {"type": "params", "revision", "applies_from_frame", "changed": [pointers], "params"}.
  void SetChangeListener(std::function<void(const nlohmann::json& event)> listener);

  // A calibration the rig now runs (CalibrationService's apply): the params document, the running
  // config and the base of params.json take its cameras and their pose (not the image size), so
  // that GET /api/v1/params shows what runs and params.json never holds a rig (which the config
  // file keeps: a save writes it there, and a restart reads it back from there).
  void AdoptCalibration(const camera::StereoRig& rig);

  nlohmann::json Params() override;
  nlohmann::json ParamsSchema() override;
  net::ApiAnswer PatchParams(const nlohmann::json& merge_patch, net::Role role) override;
  nlohmann::json ParamsHistory() override;
  nlohmann::json Presets() override;
  net::ApiAnswer GetPreset(const std::string& name) override;
  net::ApiAnswer PutPreset(const std::string& name, const nlohmann::json& patch,
                           net::Role role) override;
  net::ApiAnswer DeletePreset(const std::string& name, net::Role role) override;
  net::ApiAnswer ApplyPreset(const std::string& name, net::Role role) override;

 private:
  struct Candidate;  // a validated change, ready to commit
  struct Problem {
    std::string path;
    nlohmann::json value;
    std::string expected;
  };
  // The "problems" of the error envelope: [{"path", "value", "expected"}].
  static nlohmann::json ProblemsJson(const std::vector<Problem>& problems);

  // Validates `patch` against the accepted document; problems empty means `candidate` is set.
  std::vector<Problem> Evaluate(const nlohmann::json& patch, Candidate& candidate) const;
  net::ApiAnswer Commit(const nlohmann::json& patch, net::Role role, const std::string& source);
  void RestoreParams();
  void LoadPresets();
  void LoadHistory();
  std::optional<std::string> SaveParams() const;
  std::optional<std::string> SavePresets() const;
  std::optional<std::string> SaveHistory() const;
  void MoveAside(const std::filesystem::path& file, const std::string& why) const;
  nlohmann::json RestartPending() const;
  std::string NowText() const;

  const config::RovdepthConfig file_config_;
  nlohmann::json file_document_;  // ToJson(file_config_), its rig as AdoptCalibration left it
  const std::filesystem::path state_directory_;
  ApplyFunction apply_;
  Clock clock_;

  mutable std::mutex mutex_;
  nlohmann::json accepted_document_;  // the params document, restart values as accepted
  nlohmann::json started_document_;   // as the server started (restart values in force)
  config::RovdepthConfig running_;
  uint64_t revision_ = 0;
  nlohmann::json presets_ = nlohmann::json::object();  // name -> patch
  std::vector<nlohmann::json> history_;
  std::function<void(const nlohmann::json&)> listener_;
};

}  // namespace rovdepth::app
