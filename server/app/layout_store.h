#pragma once
// The dashboard layouts the pilot saves (issue 10): net::LayoutApi over one file in the state
// directory,
//
//   layouts.json  {"format": 1, "layouts": [{"name", "saved_unix_s", "document"}]}
//
// written atomically (config::SaveConfigAtomically) after every change; a change that cannot be
// saved is undone and answered 500, so the file and the answers never disagree. At construction
// the file is read; one that is unreadable, not JSON or not of that shape (a layout of another
// shape included) is moved aside as layouts.json.corrupt-UNIXTIME, with a log line, and the
// store starts empty.
//
// A layout document is {"version": 1, "dock": {...}} (shared/layout.schema.json): "dock" is
// what dockview's toJSON() gave the page, opaque to the server. At most kMaxLayouts layouts of
// at most kMaxDocumentBytes each (as compact JSON): at most 4 MiB on disk and in memory.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "net/layout_api.h"

namespace rovdepth::app {

class LayoutStore final : public net::LayoutApi {
 public:
  using Clock = std::function<int64_t()>;  // Unix time [s]
  static constexpr size_t kMaxLayouts = 64;
  static constexpr size_t kMaxDocumentBytes = 64 * 1024;
  static constexpr int kDocumentVersion = 1;

  // Reads `state_directory`/layouts.json (the directory is created if missing).
  explicit LayoutStore(std::filesystem::path state_directory, Clock clock = {});

  // The problems of `document` as a layout, as the error envelope's "problems"
  // ([{"path", "value"?, "expected"}]); empty when it is one.
  static nlohmann::json Problems(const nlohmann::json& document);

  nlohmann::json Layouts() override;
  net::ApiAnswer GetLayout(const std::string& name) override;
  net::ApiAnswer PutLayout(const std::string& name, const nlohmann::json& document,
                           net::Role role) override;
  net::ApiAnswer DeleteLayout(const std::string& name, net::Role role) override;

  size_t size() const { return layouts_.size(); }
  std::filesystem::path file() const { return file_; }

 private:
  struct Layout {
    int64_t saved_unix_s = 0;
    nlohmann::json document;
  };
  void Load();
  std::optional<std::string> Save() const;

  const std::filesystem::path file_;
  Clock clock_;
  std::map<std::string, Layout> layouts_;
};

}  // namespace rovdepth::app
