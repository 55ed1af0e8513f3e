#pragma once
// The parameters a person or a script may change while the server runs (issue 8 §1), each
// declared once: its JSON pointer into the config document, type, unit, range, default,
// description and how a change takes effect. Everything else in the config (the arm, the
// transforms, the calibration, the sources' build settings, state and access) is read-only over
// REST.
//
// shared/config.schema.json states the same types, ranges, enums, defaults and descriptions for
// the browser and ajv; config/parameter_registry_test holds the two equal, and holds every
// module's Check() (through ConfigFromJson) to the same bounds. The REST schema
// (ParamsSchema) is generated from the config schema and this table.

#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace rovdepth::config {

// How a change reaches the running server.
enum class Effect {
  kLive,     // read at the next frame
  kRebuild,  // the component is rebuilt off the hot path and swapped in at a frame boundary
  kRestart,  // accepted and saved, used from the next start
};
std::string_view Name(Effect effect);  // "live", "rebuild", "restart"

enum class ParameterType { kNumber, kInteger, kBoolean, kString, kEnum };
std::string_view SchemaTypeName(ParameterType type);  // "number", ..., "string" for kEnum too

struct Bound {
  double value = 0;
  bool exclusive = false;  // the bound itself is outside
};

struct Parameter {
  std::string_view path;  // JSON pointer into the config document, e.g. "/overlay/alpha"
  ParameterType type = ParameterType::kNumber;
  std::string_view unit;  // short symbol ("mm", "Hz", "px", "%"); empty when unitless
  std::optional<Bound> minimum, maximum;
  std::vector<std::string_view> enum_values;  // kEnum only
  nlohmann::json default_value;               // null: none (the key is required)
  std::string_view description;               // as the schema writes it
  Effect effect = Effect::kLive;
  // The branch of the union (source, joints) its path lies in: the "type" that union must have
  // for the parameter to exist ("synthetic" for the dive's /source/fps, "gige" for the
  // cameras'); empty outside the unions. One path may be declared once per branch.
  std::string_view branch = {};
};

// Two parameters that must keep an order (a range the issue calls cross-field): lower < upper.
struct OrderRule {
  std::string_view lower_path, upper_path;
};
// A parameter that must be odd (an SGBM block).
struct OddRule {
  std::string_view path;
};

// Every parameter of every branch, in document order.
std::span<const Parameter> Parameters();
// Whether `parameter` is one of `document`'s: outside the unions, or in the branch its union
// selects (document/source/type for a /source/... parameter).
bool AppliesTo(const Parameter& parameter, const nlohmann::json& document);
// The parameters of `document` (the branches it selects), in document order.
std::vector<const Parameter*> ParametersOf(const nlohmann::json& document);
// The parameter at `path` in the branches `document` selects; nullptr when there is none.
const Parameter* FindParameter(std::string_view path, const nlohmann::json& document);
std::span<const OrderRule> OrderRules();
std::span<const OddRule> OddRules();

// One way a params document breaks a rule of the registry.
struct RuleViolation {
  std::string path;      // the pointer to name (the one the change touched, if given)
  std::string expected;  // in words, naming the other parameter and its value
};
// The cross-field rules `document` breaks. `touched`: pointers a change set, so that a rule
// broken by setting its lower end names the lower end (else the upper). Values that are not
// numbers are left to the schema.
std::vector<RuleViolation> CheckRules(const nlohmann::json& document,
                                      const std::vector<std::string>& touched);

// GET /api/v1/params/schema: shared/config.schema.json with the $refs on the way to each
// parameter written out, each parameter annotated "x-effect" and "x-unit", and everything that
// holds no parameter "readOnly": true. Each discriminated union on the way (source, joints) is
// written out as the one branch that `running_document`'s tag ("type") selects: a plain object
// schema with that branch's properties, required and additionalProperties, so that the
// browser's widget generator meets no oneOf. `running_document`: the params document the
// schema describes (GET /api/v1/params); a union whose tag it does not hold, or holds with a
// value no branch has, becomes a read-only object without properties.
nlohmann::json ParamsSchema(const nlohmann::json& running_document);

}  // namespace rovdepth::config
