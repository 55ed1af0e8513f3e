// Config files: bytes -> ConfigFromText, what LoadConfig runs on a file's text (duplicate-key
// aware JSON parse, schema validation, binding and every options Check()). The config "lives" in
// the source tree's config/ folder, so "arm": "comas-arm.json" loads the shipped arm file.
//
// Invariants: a refusal has a message naming the file; an accepted config writes back (ToJson)
// to a document that passes the schema and loads again to the same document.

#include <cstddef>
#include <cstdint>
#include <string>

#include "config/rovdepth_config.h"
#include "fuzz_check.h"

namespace {

using rovdepth::config::ConfigFromJson;
using rovdepth::config::ConfigFromText;
using rovdepth::config::ConfigSchema;
using rovdepth::config::kConfigFileSchema;
using rovdepth::config::LoadResult;
using rovdepth::config::ToJson;

const std::string kFile = std::string(ROVDEPTH_SOURCE_DIR) + "/config/fuzz-input.json";

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const LoadResult result = ConfigFromText(text, kFile);
  if (!result.ok()) {
    FUZZ_CHECK(result.error.starts_with(kFile), "error without the file: %s", result.error.c_str());
    return 0;
  }
  const nlohmann::json written = ToJson(*result.config);
  const auto violations = ConfigSchema().Validate(written, kConfigFileSchema);
  FUZZ_CHECK(violations.empty(), "ToJson of an accepted config breaks the schema: %s",
             violations.empty() ? "" : violations.front().ToString().c_str());
  const LoadResult again = ConfigFromJson(written, kFile);
  FUZZ_CHECK(again.ok(), "ToJson of an accepted config does not load: %s", again.error.c_str());
  FUZZ_CHECK(ToJson(*again.config) == written, "ToJson -> ConfigFromJson -> ToJson differs");
  return 0;
}
