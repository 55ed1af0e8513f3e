#pragma once
// A validator for the subset of JSON Schema (draft 2020-12) that shared/config.schema.json
// uses, and nothing more:
//   $schema $id $defs $ref(local "#/..." only) title description default(an annotation)
//   type (string or array of: object array string number integer boolean null)
//   properties required additionalProperties(true/false only) items minItems maxItems
//   minimum maximum exclusiveMinimum exclusiveMaximum minLength enum const
//   oneOf + discriminator, only together: a discriminated union as OpenAPI and ajv define it
//   if + then/else: the condition's violations only choose the branch; a branch that fails
//     reports its own violations and one "if" at the value, as ajv does (used where a union's
//     tag may be omitted, which a discriminator does not allow: the rig's cameras, "model")
// Keywords apply as the standard says: object keywords only to objects, numeric keywords only to
// numbers, and so on; $ref applies alongside its sibling keywords. A schema that uses anything
// else is refused by Compile (a programmer error: the schema is ours), so the validator can
// never silently ignore a constraint that a second validator (ajv, in the tests) would enforce.
//
// A discriminated union, {"discriminator": {"propertyName": "type"}, "oneOf": [branch, ...]}:
// each branch an object schema ("type": "object", written inline or a local $ref with at most
// title/description beside it) whose properties.type has a string "const", distinct across the
// branches, and whose "required" lists "type"; Compile refuses anything else ("mapping"
// included). On an object the tag picks the one branch that applies, and only its violations
// are reported; a missing or non-string tag is one "discriminator" violation at the object, an
// unknown one a "discriminator" violation at the tag (…/type). Other values meet only the
// sibling keywords. ajv 8 with {discriminator: true} reports the same (path, keyword) pairs,
// its unknown-tag error being at the object (tests/config/schema.test.mjs compares the two).

#include <nlohmann/json.hpp>
#include <string>
#include <variant>
#include <vector>

namespace rovdepth::config {

// One way a JSON document breaks its schema.
struct SchemaViolation {
  std::string instance_path;  // JSON pointer of the offending value ("" = the document itself);
                              // for "required" and "additionalProperties", the key's own path
  std::string keyword;        // the schema keyword that failed: "type", "minimum", "required", ...
  std::string value;          // the offending value as compact JSON (shortened); empty if missing
  std::string expected;       // what the schema asks for, in words
  // "/matcher/elas/beta = 20: expected at most 10" or "/rig/left/fx_px is missing: expected ..."
  std::string ToString() const;
};

class JsonSchema {
 public:
  // The schema, or why it is not one this validator understands (naming the schema path and
  // the keyword).
  static std::variant<JsonSchema, std::string> Compile(nlohmann::json document);

  // Every violation of the (sub)schema found at JSON pointer `schema_pointer` in the schema
  // document ("" = the root, "/$defs/arm_file" = the arm file), in a deterministic order.
  // Precondition: HasSchemaAt(schema_pointer).
  std::vector<SchemaViolation> Validate(const nlohmann::json& instance,
                                        const std::string& schema_pointer = "") const;
  bool HasSchemaAt(const std::string& schema_pointer) const;

  const nlohmann::json& document() const { return document_; }

 private:
  explicit JsonSchema(nlohmann::json document) : document_(std::move(document)) {}
  void ValidateNode(const nlohmann::json& schema, const nlohmann::json& instance,
                    const std::string& instance_path, std::vector<SchemaViolation>& out) const;
  // "oneOf" with a "discriminator" (schema has both), applied to an object instance.
  void ValidateUnion(const nlohmann::json& schema, const nlohmann::json& instance,
                     const std::string& instance_path, std::vector<SchemaViolation>& out) const;

  nlohmann::json document_;
};

// Appends `key` to JSON pointer `pointer`, escaping '~' and '/' (RFC 6901).
std::string JsonPointerAppend(const std::string& pointer, const std::string& key);

}  // namespace rovdepth::config
