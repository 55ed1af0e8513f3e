// The parameter registry against the schema and the Check()s (issue 8 §1: "the config JSON
// Schema, the REST schema and the Check()s come from that one declaration (generated, or held
// equal by a test)"): for every parameter, shared/config.schema.json at its path has the same
// type, bounds, enum, default and description, and binding (the modules' Check()s, the schema
// skipped) accepts each bound and refuses the nearest value beyond it.

#include "config/parameter_registry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <set>

#include "config/rovdepth_config.h"

namespace rovdepth::config {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

const fs::path kShippedConfig = fs::path(ROVDEPTH_SOURCE_DIR) / "config" / "synthetic-dive.json";
// The other branch of the source union that holds parameters: the GigE cameras.
const fs::path kGigeConfig = fs::path(ROVDEPTH_SOURCE_DIR) / "config" / "fake-gige.json";

// `node` with its $refs followed and, for a discriminated union, the branch that `value`'s
// tag selects (nullptr when it selects none).
const json* Resolve(const json& schema, const json* node, const json* value) {
  while (node != nullptr) {
    if (node->contains("$ref") && !node->contains("properties") && !node->contains("type") &&
        !node->contains("enum")) {
      node = &schema.at(json::json_pointer(node->at("$ref").get<std::string>().substr(1)));
    } else if (node->contains("discriminator")) {
      const std::string tag = node->at("discriminator").at("propertyName").get<std::string>();
      const json* branch = nullptr;
      for (const json& candidate : node->at("oneOf")) {
        const json* target = Resolve(schema, &candidate, nullptr);
        if (value != nullptr && value->is_object() && value->contains(tag) &&
            target->at("properties").at(tag).at("const") == value->at(tag)) {
          branch = target;
        }
      }
      node = branch;
    } else {
      return node;
    }
  }
  return nullptr;
}

// The schema that describes the value at `pointer` of the config document `document` ($refs
// followed, and in each union the branch that `document` selects). The registry's pointers
// have no escaped characters.
const json* SchemaAt(const json& schema, const std::string& pointer, const json& document) {
  const json* node = &schema;
  const json* value = &document;
  size_t start = 1;
  while (start <= pointer.size()) {
    const size_t end = std::min(pointer.find('/', start), pointer.size());
    const std::string key = pointer.substr(start, end - start);
    node = Resolve(schema, node, value);
    if (node == nullptr) return nullptr;
    if (!node->contains("properties") || !node->at("properties").contains(key)) return nullptr;
    node = &node->at("properties").at(key);
    value =
        value != nullptr && value->is_object() && value->contains(key) ? &value->at(key) : nullptr;
    start = end + 1;
  }
  return Resolve(schema, node, value);
}

json DocumentOf(const fs::path& file) {
  const LoadResult loaded = LoadConfig(file);
  EXPECT_TRUE(loaded.ok()) << loaded.error;
  return loaded.ok() ? ToJson(*loaded.config) : json::object();
}
json ShippedDocument() { return DocumentOf(kShippedConfig); }

// The documents that together select every branch holding parameters.
std::vector<std::pair<fs::path, json>> EveryBranchDocument() {
  return {{kShippedConfig, ShippedDocument()}, {kGigeConfig, DocumentOf(kGigeConfig)}};
}

std::string LastKey(std::string_view path) { return std::string(path.substr(path.rfind('/') + 1)); }

// The registry's parameters live in the branches the shipped config uses (/source/fps in the
// synthetic source's).
TEST(ParameterRegistry, EveryParameterMatchesTheSchema) {
  const json& schema = ConfigSchema().document();
  std::set<std::pair<std::string_view, std::string_view>> seen;
  for (const Parameter& parameter : Parameters()) {
    SCOPED_TRACE(std::string(parameter.path) + " (" + std::string(parameter.branch) + ")");
    EXPECT_TRUE(seen.insert({parameter.branch, parameter.path}).second) << "declared twice";
    json document;
    for (const auto& [file, candidate] : EveryBranchDocument()) {
      if (AppliesTo(parameter, candidate)) document = candidate;
    }
    ASSERT_FALSE(document.is_null()) << "no shipped config selects its branch";
    const json* node = SchemaAt(schema, std::string(parameter.path), document);
    ASSERT_NE(node, nullptr) << "no schema at this path";
    if (parameter.type == ParameterType::kEnum) {
      ASSERT_TRUE(node->contains("enum"));
      std::vector<std::string> values;
      for (std::string_view value : parameter.enum_values) values.emplace_back(value);
      EXPECT_EQ(node->at("enum"), json(values));
      if (node->contains("type")) {
        EXPECT_EQ(node->at("type"), "string");
      }
    } else {
      EXPECT_FALSE(node->contains("enum"));
      ASSERT_TRUE(node->contains("type"));
      EXPECT_EQ(node->at("type"), SchemaTypeName(parameter.type));
    }
    const auto expect_bound = [&](const std::optional<Bound>& bound, const char* inclusive,
                                  const char* exclusive) {
      if (!bound) {
        EXPECT_FALSE(node->contains(inclusive)) << inclusive;
        EXPECT_FALSE(node->contains(exclusive)) << exclusive;
        return;
      }
      const char* keyword = bound->exclusive ? exclusive : inclusive;
      const char* other = bound->exclusive ? inclusive : exclusive;
      ASSERT_TRUE(node->contains(keyword)) << keyword;
      EXPECT_EQ(node->at(keyword).get<double>(), bound->value) << keyword;
      EXPECT_FALSE(node->contains(other)) << other;
    };
    expect_bound(parameter.minimum, "minimum", "exclusiveMinimum");
    expect_bound(parameter.maximum, "maximum", "exclusiveMaximum");
    EXPECT_EQ(node->value("description", ""), parameter.description);
    if (parameter.default_value.is_null()) {
      EXPECT_FALSE(node->contains("default"));
    } else {
      ASSERT_TRUE(node->contains("default"));
      EXPECT_EQ(node->at("default"), parameter.default_value);
    }
    const bool numeric =
        parameter.type == ParameterType::kNumber || parameter.type == ParameterType::kInteger;
    EXPECT_EQ(numeric, parameter.minimum.has_value() && parameter.maximum.has_value())
        << "every number has both bounds, and only numbers have bounds";
  }
}

TEST(ParameterRegistry, EveryParameterIsInTheParamsDocument) {
  for (const auto& [file, document] : EveryBranchDocument()) {
    for (const Parameter* parameter : ParametersOf(document)) {
      EXPECT_TRUE(document.contains(json::json_pointer(std::string(parameter->path))))
          << parameter->path << " in " << file;
    }
  }
}

// A path declared in two branches is two parameters; each document sees its own.
TEST(ParameterRegistry, LookupsUseTheBranchTheDocumentSelects) {
  const json dive = ShippedDocument();
  const json cameras = DocumentOf(kGigeConfig);
  const Parameter* dive_fps = FindParameter("/source/fps", dive);
  const Parameter* camera_fps = FindParameter("/source/fps", cameras);
  ASSERT_NE(dive_fps, nullptr);
  ASSERT_NE(camera_fps, nullptr);
  EXPECT_EQ(dive_fps->branch, "synthetic");
  EXPECT_EQ(camera_fps->branch, "gige");
  EXPECT_EQ(dive_fps->maximum->value, 120);
  EXPECT_EQ(camera_fps->maximum->value, 200);
  EXPECT_EQ(FindParameter("/source/haze", cameras), nullptr);
  EXPECT_EQ(FindParameter("/source/exposure_us", dive), nullptr);
  EXPECT_NE(FindParameter("/source/exposure_us", cameras), nullptr);
  EXPECT_NE(FindParameter("/overlay/alpha", cameras), nullptr) << "outside the unions: both";
  EXPECT_EQ(FindParameter("/source/fps", json::object()), nullptr) << "no source: no branch";
}

// The value `steps` representable numbers (or integers) from `value` towards `direction`.
json Step(const Parameter& parameter, double value, double direction) {
  if (parameter.type == ParameterType::kInteger) {
    return json(static_cast<int64_t>(value + direction));
  }
  return json(std::nextafter(value, direction * std::numeric_limits<double>::infinity()));
}

// Sets `path` in `document`, moving the other end of an order rule out of the way so that only
// the bound under test can refuse the document.
void SetWithPartners(json& document, std::string_view path, const json& value) {
  document[json::json_pointer(std::string(path))] = value;
  const auto extreme = [&](std::string_view other, bool want_max) {
    const Parameter* partner = FindParameter(other, document);
    const Bound bound = want_max ? *partner->maximum : *partner->minimum;
    json extreme_value(bound.value);
    if (bound.exclusive) extreme_value = Step(*partner, bound.value, want_max ? -1 : 1);
    if (partner->type == ParameterType::kInteger) {
      extreme_value = static_cast<int64_t>(extreme_value.get<double>());
    }
    document[json::json_pointer(std::string(other))] = extreme_value;
  };
  for (const OrderRule& rule : OrderRules()) {
    if (rule.lower_path == path) extreme(rule.upper_path, true);
    if (rule.upper_path == path) extreme(rule.lower_path, false);
  }
}

TEST(ParameterRegistry, ChecksAcceptEachBoundAndRefuseJustBeyondIt) {
  json base = ShippedDocument();
  // A principal point near the corner, so that the image sides can shrink to their minimum.
  for (const char* side : {"left", "right"}) {
    base["rig"][side]["cx_px"] = 1;
    base["rig"][side]["cy_px"] = 1;
  }
  ASSERT_TRUE(ConfigFromJson(base, kShippedConfig).ok());
  const json gige = DocumentOf(kGigeConfig);
  int bounds_tested = 0;
  for (const Parameter& parameter : Parameters()) {
    // The parameters outside the unions are tested on the dive; the cameras' branch on its own
    // document (whose image size must stay the cameras').
    const bool camera_branch = parameter.branch == "gige";
    const json& document = camera_branch ? gige : base;
    const fs::path& file = camera_branch ? kGigeConfig : kShippedConfig;
    ASSERT_TRUE(AppliesTo(parameter, document)) << parameter.path;
    for (const bool is_minimum : {true, false}) {
      const std::optional<Bound>& bound = is_minimum ? parameter.minimum : parameter.maximum;
      if (!bound) continue;
      const double inward = is_minimum ? 1 : -1;
      const json inside = bound->exclusive ? Step(parameter, bound->value, inward)
                          : parameter.type == ParameterType::kInteger
                              ? json(static_cast<int64_t>(bound->value))
                              : json(bound->value);
      const json outside = bound->exclusive ? (parameter.type == ParameterType::kInteger
                                                   ? json(static_cast<int64_t>(bound->value))
                                                   : json(bound->value))
                                            : Step(parameter, bound->value, -inward);
      SCOPED_TRACE(std::string(parameter.path) + (is_minimum ? " minimum " : " maximum ") +
                   "inside " + inside.dump() + ", outside " + outside.dump());
      json accepted = document;
      SetWithPartners(accepted, parameter.path, inside);
      const LoadResult checked = ConfigFromJson(accepted, file, Validation::kChecksOnly);
      EXPECT_TRUE(checked.ok()) << checked.error;
      EXPECT_TRUE(ConfigFromJson(accepted, file).ok());  // and the schema agrees
      json refused = document;
      SetWithPartners(refused, parameter.path, outside);
      const LoadResult refusal = ConfigFromJson(refused, file, Validation::kChecksOnly);
      ASSERT_FALSE(refusal.ok()) << "the Check() lets " << outside.dump() << " through";
      EXPECT_NE(refusal.error.find(LastKey(parameter.path)), std::string::npos) << refusal.error;
      EXPECT_FALSE(ConfigFromJson(refused, file).ok());
      ++bounds_tested;
    }
  }
  EXPECT_GT(bounds_tested, 80);
}

// Every bounded scalar number of the config schema (a parameter or not) that applies to
// `value` (the part of a config document at `pointer`): the pointer and its schema, walking
// properties, $refs and the branches the document selects.
void CollectBoundedNumbers(const json& schema, const json& node, const std::string& pointer,
                           const json* value, std::vector<std::pair<std::string, json>>& out) {
  const json* resolved = Resolve(schema, &node, value);
  if (resolved == nullptr) return;
  if (resolved->contains("properties")) {
    for (const auto& [key, child] : resolved->at("properties").items()) {
      const json* child_value = value != nullptr && value->is_object() && value->contains(key)
                                    ? &value->at(key)
                                    : nullptr;
      CollectBoundedNumbers(schema, child, JsonPointerAppend(pointer, key), child_value, out);
    }
    return;
  }
  const json type = resolved->value("type", json());
  if (type != "number" && type != "integer") return;
  out.emplace_back(pointer, *resolved);
}

// The same for the numbers of the modules' options that are not parameters (read-only over
// REST, but written in config files): each Check() holds the schema's bounds too. The arm and
// the calibration are left to the schema (their structs check consistency, not ranges), and
// /source/seed to its type (a uint32_t cannot hold a value beyond its bounds).
void ExpectChecksHoldTheOtherBounds(const json& base, const fs::path& file);

TEST(ParameterRegistry, ChecksHoldTheSchemasBoundsOfTheOtherOptionsToo) {
  for (const auto& [file, base] : EveryBranchDocument()) {
    SCOPED_TRACE(file.string());
    ExpectChecksHoldTheOtherBounds(base, file);
  }
}

void ExpectChecksHoldTheOtherBounds(const json& base, const fs::path& file) {
  const auto is_options = [](const std::string& pointer) {
    for (const char* section :
         {"/source/", "/joints/", "/matcher/", "/overlay/", "/nearest_surface/", "/staleness/",
          "/rectification/", "/streams/", "/server/"}) {
      if (pointer.rfind(section, 0) == 0) return pointer != "/source/seed";
    }
    return false;
  };
  const json& schema = ConfigSchema().document();
  std::vector<std::pair<std::string, json>> numbers;
  CollectBoundedNumbers(schema, schema, "", &base, numbers);
  int tested = 0;
  for (const auto& [pointer, node] : numbers) {
    if (FindParameter(pointer, base) != nullptr || !is_options(pointer)) continue;
    ASSERT_TRUE(base.contains(json::json_pointer(pointer))) << pointer;
    for (const bool is_minimum : {true, false}) {
      const char* inclusive = is_minimum ? "minimum" : "maximum";
      const char* exclusive = is_minimum ? "exclusiveMinimum" : "exclusiveMaximum";
      if (!node.contains(inclusive) && !node.contains(exclusive)) continue;
      const bool is_exclusive = node.contains(exclusive);
      const double bound = node.at(is_exclusive ? exclusive : inclusive).get<double>();
      const bool integer = node.at("type") == "integer";
      const double outward = is_minimum ? -1 : 1;
      json outside = is_exclusive ? json(bound)
                     : integer    ? json(static_cast<int64_t>(bound + outward))
                                  : json(std::nextafter(bound, outward * 1e300));
      if (integer && is_exclusive) outside = static_cast<int64_t>(bound);
      json refused = base;
      refused[json::json_pointer(pointer)] = outside;
      SCOPED_TRACE(pointer + " = " + outside.dump());
      EXPECT_FALSE(ConfigFromJson(refused, file, Validation::kChecksOnly).ok())
          << "binding lets it through; only the schema refuses it";
      ++tested;
    }
  }
  EXPECT_GE(tested, 8);
}

TEST(ParameterRegistry, CrossFieldRulesAreTheBindingsRules) {
  const json base = ShippedDocument();
  for (const OrderRule& rule : OrderRules()) {
    SCOPED_TRACE(std::string(rule.lower_path) + " < " + std::string(rule.upper_path));
    json equal = base;
    const json::json_pointer lower{std::string(rule.lower_path)};
    const json::json_pointer upper{std::string(rule.upper_path)};
    equal[lower] = equal[upper];
    EXPECT_FALSE(ConfigFromJson(equal, kShippedConfig, Validation::kChecksOnly).ok());
    const std::vector<RuleViolation> by_lower = CheckRules(equal, {std::string(rule.lower_path)});
    ASSERT_EQ(by_lower.size(), 1u);
    EXPECT_EQ(by_lower[0].path, rule.lower_path);
    EXPECT_NE(by_lower[0].expected.find(std::string(rule.upper_path)), std::string::npos);
    const std::vector<RuleViolation> by_upper = CheckRules(equal, {std::string(rule.upper_path)});
    ASSERT_EQ(by_upper.size(), 1u);
    EXPECT_EQ(by_upper[0].path, rule.upper_path);
    json ordered = base;
    ordered[upper] = ordered[lower].get<double>() + 1;
    if (FindParameter(rule.upper_path, base)->type == ParameterType::kInteger) {
      ordered[upper] = ordered[lower].get<int>() + 1;
    }
    EXPECT_TRUE(ConfigFromJson(ordered, kShippedConfig, Validation::kChecksOnly).ok());
    EXPECT_TRUE(CheckRules(ordered, {}).empty());
  }
  for (const OddRule& rule : OddRules()) {
    json even = base;
    even[json::json_pointer(std::string(rule.path))] = 6;
    EXPECT_FALSE(ConfigFromJson(even, kShippedConfig, Validation::kChecksOnly).ok());
    ASSERT_EQ(CheckRules(even, {}).size(), 1u);
    EXPECT_EQ(CheckRules(even, {})[0].path, rule.path);
    even[json::json_pointer(std::string(rule.path))] = 7;
    EXPECT_TRUE(CheckRules(even, {}).empty());
  }
  EXPECT_TRUE(CheckRules(base, {}).empty());
}

// Every value of the schema under `node` is either a parameter (x-effect) or read-only
// (readOnly, here or above).
void ExpectEveryLeafClassified(const json& node, const std::string& pointer, bool read_only,
                               int& parameters, const json& document) {
  read_only = read_only || node.value("readOnly", false);
  if (node.contains("x-effect")) {
    ++parameters;
    EXPECT_FALSE(read_only) << pointer;
    const Parameter* parameter = FindParameter(pointer, document);
    ASSERT_NE(parameter, nullptr) << pointer;
    EXPECT_EQ(node.at("x-effect"), Name(parameter->effect)) << pointer;
    if (!parameter->unit.empty()) {
      EXPECT_EQ(node.at("x-unit"), parameter->unit) << pointer;
    }
    return;
  }
  if (node.contains("properties")) {
    for (const auto& [key, child] : node.at("properties").items()) {
      ExpectEveryLeafClassified(child, JsonPointerAppend(pointer, key), read_only, parameters,
                                document);
    }
    return;
  }
  EXPECT_TRUE(read_only) << pointer << " is neither a parameter nor read-only";
}

// Anywhere in `node`: a "oneOf" or "discriminator" key (their pointers).
void CollectUnions(const json& node, const std::string& pointer, std::vector<std::string>& out) {
  if (node.is_object()) {
    for (const auto& [key, child] : node.items()) {
      if (key == "oneOf" || key == "discriminator") out.push_back(JsonPointerAppend(pointer, key));
      CollectUnions(child, JsonPointerAppend(pointer, key), out);
    }
  } else if (node.is_array()) {
    for (size_t i = 0; i < node.size(); ++i) {
      CollectUnions(node[i], pointer + "/" + std::to_string(i), out);
    }
  }
}

TEST(ParameterRegistry, ParamsSchemaMarksEffectsUnitsAndReadOnlyParts) {
  for (const auto& [file, document] : EveryBranchDocument()) {
    int parameters = 0;
    ExpectEveryLeafClassified(ParamsSchema(document), "", false, parameters, document);
    EXPECT_EQ(parameters, static_cast<int>(ParametersOf(document).size())) << file;
  }
  const json schema = ParamsSchema(ShippedDocument());
  const json& properties = schema.at("properties");
  EXPECT_TRUE(properties.at("arm").at("readOnly").get<bool>());
  EXPECT_TRUE(properties.at("housing_from_camera").at("readOnly").get<bool>());
  EXPECT_TRUE(properties.at("rig").at("properties").at("left").at("readOnly").get<bool>());
  EXPECT_EQ(properties.at("rig").at("properties").at("image_width_px").at("x-effect"), "restart");
  EXPECT_EQ(properties.at("overlay").at("properties").at("max_distance_mm").at("x-unit"), "mm");
  EXPECT_EQ(properties.at("overlay").at("properties").at("colormap").at("x-effect"), "live");
  // The $ref to the SGBM parameters is written out, so that its fields carry their effect.
  const json& sgbm = properties.at("matcher").at("properties").at("sgbm");
  EXPECT_FALSE(sgbm.contains("$ref"));
  EXPECT_EQ(sgbm.at("properties").at("block_size").at("x-effect"), "rebuild");
  EXPECT_EQ(sgbm.at("description"), "Parameters of the SGBM matcher.");  // the sibling wins
  EXPECT_EQ(properties.at("streams")
                .at("properties")
                .at("left")
                .at("properties")
                .at("max_fps")
                .at("x-unit"),
            "Hz");
  EXPECT_TRUE(properties.at("access").at("readOnly").get<bool>());
  EXPECT_TRUE(properties.at("state").at("readOnly").get<bool>());
  // The config schema itself is unchanged (the annotations are on a copy).
  EXPECT_FALSE(ConfigSchema().document().at("properties").at("arm").contains("readOnly"));
}

// The unions are written out as the branches the running document selects: plain object
// schemas, as the browser's widgets expect.
TEST(ParameterRegistry, ParamsSchemaWritesEachUnionAsTheRunningBranch) {
  const json document = ShippedDocument();
  const json schema = ParamsSchema(document);
  std::vector<std::string> unions;
  CollectUnions(schema, "", unions);
  EXPECT_EQ(unions, std::vector<std::string>{});
  const json& source = schema.at("properties").at("source");
  const json& synthetic = ConfigSchema().document().at("$defs").at("source_synthetic");
  EXPECT_EQ(source.at("type"), "object");
  EXPECT_EQ(source.at("additionalProperties"), false);
  EXPECT_EQ(source.at("required"), synthetic.at("required"));
  EXPECT_EQ(source.at("description"),
            ConfigSchema().document().at("properties").at("source").at("description"));
  EXPECT_FALSE(source.contains("readOnly"));
  std::set<std::string> keys;
  for (const auto& [key, child] : source.at("properties").items()) keys.insert(key);
  std::set<std::string> branch_keys;
  for (const auto& [key, child] : synthetic.at("properties").items()) branch_keys.insert(key);
  EXPECT_EQ(keys, branch_keys);
  EXPECT_EQ(source.at("properties").at("fps").at("x-effect"), "live");
  EXPECT_EQ(source.at("properties").at("fps").at("x-unit"), "Hz");
  EXPECT_TRUE(source.at("properties").at("type").at("readOnly").get<bool>());
  EXPECT_EQ(source.at("properties").at("type").at("const"), "synthetic");
  const json& joints = schema.at("properties").at("joints");
  EXPECT_TRUE(joints.at("readOnly").get<bool>());  // holds no parameter
  EXPECT_EQ(joints.at("properties").at("type").at("const"), "simulated");
  EXPECT_TRUE(joints.at("properties").contains("period_s"));
  EXPECT_EQ(joints.at("additionalProperties"), false);

  // Another document, another branch.
  json fixed = document;
  fixed["joints"] = {{"type", "fixed"}, {"q_deg", {0, 0, 0, 0, 0}}};
  const json fixed_joints = ParamsSchema(fixed).at("properties").at("joints");
  EXPECT_EQ(fixed_joints.at("properties").at("type").at("const"), "fixed");
  EXPECT_FALSE(fixed_joints.at("properties").contains("period_s"));
  EXPECT_EQ(fixed_joints.at("required"), json({"type", "q_deg"}));
  EXPECT_TRUE(fixed_joints.at("readOnly").get<bool>());

  // No tag to choose by: a read-only object, its parameters not offered.
  json untagged = document;
  untagged["source"].erase("type");
  const json untagged_source = ParamsSchema(untagged).at("properties").at("source");
  EXPECT_TRUE(untagged_source.at("readOnly").get<bool>());
  EXPECT_FALSE(untagged_source.contains("properties"));
  EXPECT_FALSE(untagged_source.contains("oneOf"));
  // The cameras' branch: their own controls, with their own ranges; the rest read-only.
  const json gige_source =
      ParamsSchema(DocumentOf(kGigeConfig)).at("properties").at("source").at("properties");
  EXPECT_EQ(gige_source.at("type").at("const"), "gige");
  EXPECT_EQ(gige_source.at("exposure_us").at("x-effect"), "live");
  EXPECT_EQ(gige_source.at("exposure_us").at("x-unit"), "us");
  EXPECT_EQ(gige_source.at("gain").at("x-effect"), "live");
  EXPECT_EQ(gige_source.at("fps").at("maximum"), 200);
  EXPECT_TRUE(gige_source.at("left_camera").at("readOnly").get<bool>());
  EXPECT_TRUE(gige_source.at("width_px").at("readOnly").get<bool>());
  EXPECT_FALSE(gige_source.contains("haze"));
}

}  // namespace
}  // namespace rovdepth::config
