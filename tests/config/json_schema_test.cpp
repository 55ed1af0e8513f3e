// The schema validator on its own: each supported keyword, the refusal of schemas outside the
// subset, and the shipped schema's own conventions (descriptions, closed objects).

#include "config/json_schema.h"

#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <string>
#include <variant>

namespace rovdepth::config {
namespace {

using nlohmann::json;

JsonSchema MustCompile(const json& document) {
  auto compiled = JsonSchema::Compile(document);
  if (const auto* why = std::get_if<std::string>(&compiled)) {
    ADD_FAILURE() << "schema refused: " << *why;
    return std::get<JsonSchema>(JsonSchema::Compile(json::object()));
  }
  return std::get<JsonSchema>(std::move(compiled));
}

std::string CompileError(const json& document) {
  auto compiled = JsonSchema::Compile(document);
  if (const auto* why = std::get_if<std::string>(&compiled)) return *why;
  return "";
}

// "path keyword" of every violation, in order.
std::vector<std::string> Violations(const JsonSchema& schema, const json& instance,
                                    const std::string& pointer = "") {
  std::vector<std::string> out;
  for (const SchemaViolation& v : schema.Validate(instance, pointer)) {
    out.push_back(v.instance_path + " " + v.keyword);
  }
  return out;
}

using Strings = std::vector<std::string>;

TEST(JsonSchemaCompile, RefusesUnknownKeywordNamingItAndWhere) {
  const std::string why =
      CompileError(json::parse(R"({"properties": {"name": {"type": "string", "maxLenght": 3}}})"));
  EXPECT_NE(why.find("unknown keyword \"maxLenght\""), std::string::npos) << why;
  EXPECT_NE(why.find("/properties/name"), std::string::npos) << why;
}

TEST(JsonSchemaCompile, RefusesKeywordsOutsideTheSubset) {
  for (const char* keyword : {"oneOf", "anyOf", "allOf", "pattern", "const", "format", "if"}) {
    json schema = {{keyword, json::array()}};
    EXPECT_NE(CompileError(schema).find("unknown keyword"), std::string::npos) << keyword;
  }
}

TEST(JsonSchemaCompile, RefusesMalformedKeywordValues) {
  EXPECT_NE(CompileError({{"type", "float"}}).find("unknown type"), std::string::npos);
  EXPECT_NE(CompileError({{"type", json::array()}}).find("empty"), std::string::npos);
  EXPECT_NE(CompileError({{"type", {"string", "string"}}}).find("twice"), std::string::npos);
  EXPECT_NE(CompileError({{"minimum", "0"}}).find("must be a number"), std::string::npos);
  EXPECT_NE(CompileError({{"minItems", -1}}).find("non-negative"), std::string::npos);
  EXPECT_NE(CompileError({{"enum", json::array()}}).find("non-empty"), std::string::npos);
  EXPECT_NE(CompileError({{"required", {1}}}).find("strings"), std::string::npos);
  EXPECT_NE(CompileError({{"additionalProperties", json::object()}}).find("true or false"),
            std::string::npos);
  EXPECT_NE(CompileError({{"items", 3}}).find("must be an object"), std::string::npos);
  EXPECT_NE(CompileError({{"description", 3}}).find("must be a string"), std::string::npos);
}

TEST(JsonSchemaCompile, RefusesReferencesItCannotFollow) {
  EXPECT_NE(CompileError({{"$ref", "other.json#/x"}}).find("local reference"), std::string::npos);
  EXPECT_NE(CompileError({{"$ref", "#/$defs/missing"}}).find("does not name a schema"),
            std::string::npos);
  const json cycle = json::parse(R"({"$defs": {"a": {"$ref": "#/$defs/b"},
                                               "b": {"$ref": "#/$defs/a"}},
                                     "$ref": "#/$defs/a"})");
  EXPECT_NE(CompileError(cycle).find("cycle"), std::string::npos) << CompileError(cycle);
}

TEST(JsonSchemaCompile, RefusesARequiredKeyThatIsNotAllowed) {
  const json schema = json::parse(
      R"({"properties": {"a": {}}, "required": ["a", "b"], "additionalProperties": false})");
  EXPECT_NE(CompileError(schema).find("requires \"b\""), std::string::npos) << CompileError(schema);
}

TEST(JsonSchemaValidate, TypeOfEachKind) {
  const JsonSchema integer = MustCompile({{"type", "integer"}});
  EXPECT_EQ(Violations(integer, 5), Strings{});
  EXPECT_EQ(Violations(integer, -5), Strings{});
  EXPECT_EQ(Violations(integer, 5.0), Strings{});  // JSON Schema: 5.0 is an integer
  EXPECT_EQ(Violations(integer, 5.5), Strings{" type"});
  EXPECT_EQ(Violations(integer, "5"), Strings{" type"});
  const JsonSchema number = MustCompile({{"type", "number"}});
  EXPECT_EQ(Violations(number, 5), Strings{});
  EXPECT_EQ(Violations(number, 0.25), Strings{});
  EXPECT_EQ(Violations(number, true), Strings{" type"});
  EXPECT_EQ(Violations(number, nullptr), Strings{" type"});
  const JsonSchema boolean = MustCompile({{"type", "boolean"}});
  EXPECT_EQ(Violations(boolean, false), Strings{});
  EXPECT_EQ(Violations(boolean, 0), Strings{" type"});
  const JsonSchema object = MustCompile({{"type", "object"}});
  EXPECT_EQ(Violations(object, json::object()), Strings{});
  EXPECT_EQ(Violations(object, json::array()), Strings{" type"});
  const JsonSchema array = MustCompile({{"type", "array"}});
  EXPECT_EQ(Violations(array, json::array()), Strings{});
  EXPECT_EQ(Violations(array, json::object()), Strings{" type"});
  const JsonSchema null = MustCompile({{"type", "null"}});
  EXPECT_EQ(Violations(null, nullptr), Strings{});
  EXPECT_EQ(Violations(null, ""), Strings{" type"});
}

TEST(JsonSchemaValidate, UnionTypeAppliesEachKindsKeywordsOnlyToThatKind) {
  const JsonSchema schema = MustCompile(json::parse(R"({
    "type": ["string", "object"], "minLength": 2,
    "properties": {"a": {"type": "number"}}, "required": ["a"]})"));
  EXPECT_EQ(Violations(schema, "ab"), Strings{});
  EXPECT_EQ(Violations(schema, "a"), Strings{" minLength"});
  EXPECT_EQ(Violations(schema, json{{"a", 1}}), Strings{});
  EXPECT_EQ(Violations(schema, json::object()), Strings{"/a required"});
  EXPECT_EQ(Violations(schema, 3), Strings{" type"});
  const std::vector<SchemaViolation> v = schema.Validate(3);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].expected, "a string or an object");
}

TEST(JsonSchemaValidate, NumericBoundsAtAndBeyondTheLimit) {
  const JsonSchema inclusive = MustCompile({{"minimum", 0}, {"maximum", 10}});
  EXPECT_EQ(Violations(inclusive, 0), Strings{});
  EXPECT_EQ(Violations(inclusive, 10), Strings{});
  EXPECT_EQ(Violations(inclusive, -0.001), Strings{" minimum"});
  EXPECT_EQ(Violations(inclusive, 10.5), Strings{" maximum"});
  EXPECT_EQ(Violations(inclusive, "20"), Strings{});  // bounds apply to numbers only
  const JsonSchema exclusive = MustCompile({{"exclusiveMinimum", 0}, {"exclusiveMaximum", 1}});
  EXPECT_EQ(Violations(exclusive, 0.5), Strings{});
  EXPECT_EQ(Violations(exclusive, 0), Strings{" exclusiveMinimum"});
  EXPECT_EQ(Violations(exclusive, 1), Strings{" exclusiveMaximum"});
  const JsonSchema unsigned_range = MustCompile({{"minimum", 0}, {"maximum", 4294967295u}});
  EXPECT_EQ(Violations(unsigned_range, 4294967295u), Strings{});
  EXPECT_EQ(Violations(unsigned_range, 4294967296u), Strings{" maximum"});
}

TEST(JsonSchemaValidate, MessagesNameThePathTheValueAndTheBound) {
  const JsonSchema schema = MustCompile(json::parse(R"({
    "properties": {"elas": {"properties": {"beta": {"type": "number", "maximum": 10}}}}})"));
  const std::vector<SchemaViolation> v = schema.Validate(json::parse(R"({"elas": {"beta": 20}})"));
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].instance_path, "/elas/beta");
  EXPECT_EQ(v[0].keyword, "maximum");
  EXPECT_EQ(v[0].value, "20");
  EXPECT_EQ(v[0].ToString(), "/elas/beta = 20: expected at most 10");
}

TEST(JsonSchemaValidate, Enum) {
  const JsonSchema schema = MustCompile({{"enum", {"sgbm", "elas", 3}}});
  EXPECT_EQ(Violations(schema, "elas"), Strings{});
  EXPECT_EQ(Violations(schema, 3.0), Strings{});  // same number
  const std::vector<SchemaViolation> v = schema.Validate("bm");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].ToString(), "(document) = \"bm\": expected one of \"sgbm\", \"elas\", 3");
}

TEST(JsonSchemaValidate, MinLengthCountsCharactersNotBytes) {
  const JsonSchema schema = MustCompile({{"minLength", 2}});
  EXPECT_EQ(Violations(schema, "é"), Strings{" minLength"});  // 2 bytes, 1 character
  EXPECT_EQ(Violations(schema, "ab"), Strings{});
  EXPECT_EQ(Violations(schema, ""), Strings{" minLength"});
}

TEST(JsonSchemaValidate, ArraysItemsAndLengthWithIndexPaths) {
  const JsonSchema schema =
      MustCompile(json::parse(R"({"type": "array", "minItems": 2, "maxItems": 3,
                      "items": {"type": "number", "minimum": 0}})"));
  EXPECT_EQ(Violations(schema, {1, 2}), Strings{});
  EXPECT_EQ(Violations(schema, {1}), Strings{" minItems"});
  EXPECT_EQ(Violations(schema, {1, 2, 3, 4}), Strings{" maxItems"});
  EXPECT_EQ(Violations(schema, json::parse(R"([1, -1, "x"])")), (Strings{"/1 minimum", "/2 type"}));
}

TEST(JsonSchemaValidate, RequiredNamesTheMissingKeysOwnPath) {
  const JsonSchema schema = MustCompile(json::parse(R"({
    "properties": {"rig": {"properties": {"left": {"required": ["fx_px", "fy_px"]}}}}})"));
  const std::vector<SchemaViolation> v =
      schema.Validate(json::parse(R"({"rig": {"left": {"fy_px": 700}}})"));
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].instance_path, "/rig/left/fx_px");
  EXPECT_EQ(v[0].keyword, "required");
  EXPECT_EQ(v[0].ToString(), "/rig/left/fx_px is missing: expected a value (this key is required)");
}

TEST(JsonSchemaValidate, AdditionalPropertiesFalseNamesTheKeyAndWhatIsAllowed) {
  const JsonSchema closed = MustCompile(json::parse(
      R"({"properties": {"block_size": {}, "threads": {}}, "additionalProperties": false})"));
  const std::vector<SchemaViolation> v = closed.Validate(json{{"blok_size", 5}, {"threads", 1}});
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].instance_path, "/blok_size");
  EXPECT_EQ(v[0].keyword, "additionalProperties");
  EXPECT_EQ(v[0].ToString(),
            "/blok_size = 5: expected no such key here (allowed: block_size, threads)");
  const JsonSchema open = MustCompile(json::parse(R"({"properties": {"a": {}}})"));
  EXPECT_EQ(Violations(open, json{{"b", 1}}), Strings{});
  const JsonSchema explicit_open = MustCompile({{"additionalProperties", true}});
  EXPECT_EQ(Violations(explicit_open, json{{"b", 1}}), Strings{});
}

TEST(JsonSchemaValidate, RefToDefsAppliesTogetherWithSiblings) {
  const JsonSchema schema = MustCompile(json::parse(R"({
    "$defs": {"positive": {"type": "number", "exclusiveMinimum": 0}},
    "properties": {"fx_px": {"$ref": "#/$defs/positive", "maximum": 100}}})"));
  EXPECT_EQ(Violations(schema, json{{"fx_px", 50}}), Strings{});
  EXPECT_EQ(Violations(schema, json{{"fx_px", 0}}), Strings{"/fx_px exclusiveMinimum"});
  EXPECT_EQ(Violations(schema, json{{"fx_px", 200}}), Strings{"/fx_px maximum"});
  EXPECT_TRUE(schema.HasSchemaAt("/$defs/positive"));
  EXPECT_FALSE(schema.HasSchemaAt("/$defs/negative"));
  EXPECT_FALSE(schema.HasSchemaAt("no leading slash"));
  EXPECT_EQ(Violations(schema, -1, "/$defs/positive"), Strings{" exclusiveMinimum"});
}

TEST(JsonSchemaValidate, CollectsEveryViolationNotJustTheFirst) {
  const JsonSchema schema = MustCompile(json::parse(R"({
    "properties": {"a": {"type": "integer"}, "b": {"minimum": 0}, "c": {}},
    "required": ["a", "b", "c"], "additionalProperties": false,
    "$defs": {}})"));
  EXPECT_EQ(Violations(schema, json::parse(R"({"a": 1.5, "b": -1, "d": 0})")),
            (Strings{"/c required", "/a type", "/b minimum", "/d additionalProperties"}));
}

TEST(JsonSchemaValidate, PointerEscapesSlashAndTilde) {
  EXPECT_EQ(JsonPointerAppend("/a", "b/c~d"), "/a/b~1c~0d");
  const JsonSchema schema = MustCompile({{"additionalProperties", false}});
  EXPECT_EQ(Violations(schema, json{{"x/y", 1}}), Strings{"/x~1y additionalProperties"});
}

TEST(JsonSchemaValidate, LongValuesAreShortenedAtACharacterBoundary) {
  const JsonSchema schema = MustCompile({{"type", "number"}});
  const std::string long_text(200, 'e');
  const std::vector<SchemaViolation> v = schema.Validate("é" + long_text + "é");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_LE(v[0].value.size(), 80u);
  EXPECT_EQ(v[0].value.substr(v[0].value.size() - 3), "...");
  EXPECT_NO_THROW(json(v[0].ToString()).dump());  // still valid UTF-8
}

// The shipped schema: compiles, and follows the project's conventions (every field described,
// every object closed).
TEST(ShippedSchema, CompilesAndEveryFieldIsDescribedAndEveryObjectClosed) {
  std::ifstream in(std::string(ROVDEPTH_SOURCE_DIR) + "/shared/config.schema.json");
  ASSERT_TRUE(in) << "cannot open shared/config.schema.json";
  const json document = json::parse(in);
  const JsonSchema schema = MustCompile(document);
  EXPECT_TRUE(schema.HasSchemaAt("/$defs/arm_file"));
  std::vector<std::string> problems;
  std::function<void(const json&, const std::string&)> walk = [&](const json& node,
                                                                  const std::string& path) {
    if (!node.is_object()) return;
    if (!node.contains("description")) problems.push_back(path + " has no description");
    if (node.contains("properties") && node.value("additionalProperties", true) != false) {
      problems.push_back(path + " does not say additionalProperties: false");
    }
    for (const char* children : {"properties", "$defs"}) {
      if (!node.contains(children)) continue;
      for (auto child = node.at(children).begin(); child != node.at(children).end(); ++child) {
        walk(*child, path + "/" + children + "/" + child.key());
      }
    }
    if (node.contains("items")) walk(node.at("items"), path + "/items");
  };
  walk(document, "");
  EXPECT_EQ(problems, Strings{});
}

}  // namespace
}  // namespace rovdepth::config
