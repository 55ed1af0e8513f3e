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
  for (const char* keyword : {"anyOf", "allOf", "pattern", "format", "dependentSchemas", "not"}) {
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
  // An object that Compile never checked as a schema (a default value, the $defs object).
  const json into_default = json::parse(R"({"properties": {
    "a": {"default": {"minimum": "x"}}, "b": {"$ref": "#/properties/a/default"}}})");
  const std::string why = CompileError(into_default);
  EXPECT_NE(why.find("schema /properties/b: \"$ref\" \"#/properties/a/default\" names no schema "
                     "position"),
            std::string::npos)
      << why;
  EXPECT_NE(
      CompileError({{"$defs", json::object()}, {"$ref", "#/$defs"}}).find("no schema position"),
      std::string::npos);
  EXPECT_EQ(CompileError(json::parse(R"({"properties": {"a": {"$ref": "#"}}})")), "");
  EXPECT_EQ(CompileError(json::parse(R"({"items": {}, "properties": {"a": {"$ref": "#/items"}}})")),
            "");
}

TEST(JsonSchemaCompile, RefusesARequiredKeyThatIsNotAllowed) {
  const json schema = json::parse(
      R"({"properties": {"a": {}}, "required": ["a", "b"], "additionalProperties": false})");
  EXPECT_NE(CompileError(schema).find("requires \"b\""), std::string::npos) << CompileError(schema);
}

// A discriminated union of two branches, "a" by $ref and "b" inline, at /properties/j.
json UnionSchema() {
  return json::parse(R"({
    "type": "object",
    "properties": {
      "j": {"type": "object", "discriminator": {"propertyName": "type"},
            "oneOf": [{"$ref": "#/$defs/a", "description": "branch a"},
                      {"type": "object",
                       "properties": {"type": {"const": "b"}, "y": {"type": "string"}},
                       "required": ["type", "y"], "additionalProperties": false}]}
    },
    "$defs": {
      "a": {"type": "object",
            "properties": {"type": {"const": "a"}, "x": {"type": "number", "maximum": 3}},
            "required": ["type"], "additionalProperties": false}
    }})");
}

// UnionSchema() with `edit` applied to it.
json EditedUnion(const std::function<void(json&)>& edit) {
  json schema = UnionSchema();
  edit(schema);
  return schema;
}

TEST(JsonSchemaCompile, AcceptsADiscriminatedUnion) { EXPECT_EQ(CompileError(UnionSchema()), ""); }

TEST(JsonSchemaCompile, RefusesOneOfAndDiscriminatorApart) {
  const std::string alone =
      CompileError(EditedUnion([](json& s) { s["properties"]["j"].erase("discriminator"); }));
  EXPECT_NE(alone.find("\"oneOf\" is supported only with a \"discriminator\""), std::string::npos)
      << alone;
  EXPECT_NE(alone.find("schema /properties/j"), std::string::npos) << alone;
  const std::string lone =
      CompileError(EditedUnion([](json& s) { s["properties"]["j"].erase("oneOf"); }));
  EXPECT_NE(lone.find("\"discriminator\" needs \"oneOf\""), std::string::npos) << lone;
  EXPECT_NE(lone.find("schema /properties/j"), std::string::npos) << lone;
}

TEST(JsonSchemaCompile, RefusesMalformedDiscriminators) {
  const auto with_discriminator = [](json discriminator) {
    return CompileError(
        EditedUnion([&](json& s) { s["properties"]["j"]["discriminator"] = discriminator; }));
  };
  const std::pair<json, const char*> cases[] = {
      {"type", "must be an object"},
      {json::object(), "needs \"propertyName\""},
      {{{"propertyName", 3}}, "non-empty string"},
      {{{"propertyName", ""}}, "non-empty string"},
      {{{"propertyName", "type"}, {"mapping", {{"a", "#/$defs/a"}}}}, "\"mapping\", which is not"},
      {{{"propertyName", "type"}, {"tagName", "x"}}, "unknown setting \"tagName\""},
  };
  for (const auto& [discriminator, words] : cases) {
    const std::string why = with_discriminator(discriminator);
    EXPECT_NE(why.find(words), std::string::npos) << discriminator.dump() << ": " << why;
    EXPECT_NE(why.find("schema /properties/j: \"discriminator\""), std::string::npos) << why;
  }
}

TEST(JsonSchemaCompile, RefusesMalformedOneOfLists) {
  for (const json& branches : {json("x"), json::array(), json::object()}) {
    const std::string why =
        CompileError(EditedUnion([&](json& s) { s["properties"]["j"]["oneOf"] = branches; }));
    EXPECT_NE(why.find("\"oneOf\" must be a non-empty list"), std::string::npos) << why;
  }
  const std::string not_a_schema =
      CompileError(EditedUnion([](json& s) { s["properties"]["j"]["oneOf"][1] = 7; }));
  EXPECT_NE(not_a_schema.find("schema /properties/j/oneOf/1: a schema must be an object"),
            std::string::npos)
      << not_a_schema;
  // A branch is checked like any schema, and named by its path.
  const std::string inside = CompileError(EditedUnion(
      [](json& s) { s["properties"]["j"]["oneOf"][1]["properties"]["y"]["pattren"] = 1; }));
  EXPECT_NE(inside.find("schema /properties/j/oneOf/1/properties/y: unknown keyword \"pattren\""),
            std::string::npos)
      << inside;
}

TEST(JsonSchemaCompile, RefusesBranchesThatDoNotNameTheirTag) {
  const std::pair<std::function<void(json&)>, const char*> cases[] = {
      // A $ref branch with a rule beside it (ajv would then not follow the $ref to the tag).
      {[](json& s) { s["properties"]["j"]["oneOf"][0]["type"] = "object"; },
       "/properties/j/oneOf/0: a branch of a discriminated union is either an object schema or "
       "a \"$ref\" to one"},
      {[](json& s) { s["$defs"]["a"].erase("type"); },
       "/properties/j/oneOf/0: a branch of a discriminated union (#/$defs/a) must say \"type\": "
       "\"object\""},
      {[](json& s) {
         s["properties"]["j"]["oneOf"][1]["type"] = {"object", "null"};
       },
       "/properties/j/oneOf/1: a branch of a discriminated union (/properties/j/oneOf/1) must say "
       "\"type\": \"object\""},
      {[](json& s) {
         s["$defs"]["a"]["properties"].erase("type");
         s["$defs"]["a"]["additionalProperties"] = true;  // so that "required" may name it
       },
       "(#/$defs/a) must have \"properties\" / \"type\" (the tag)"},
      {[](json& s) {
         s["$defs"]["a"]["properties"]["type"] = {{"enum", {"a"}}};
       },
       "(#/$defs/a) must give its tag \"type\" a string \"const\""},
      {[](json& s) {
         s["$defs"]["a"]["properties"]["type"] = {{"const", 1}};
       },
       "(#/$defs/a) must give its tag \"type\" a string \"const\""},
      {[](json& s) { s["$defs"]["a"]["required"] = json::array(); },
       "(#/$defs/a) must list its tag \"type\" in \"required\""},
      {[](json& s) { s["$defs"]["a"].erase("required"); },
       "(#/$defs/a) must list its tag \"type\" in \"required\""},
      {[](json& s) { s["properties"]["j"]["oneOf"][1]["properties"]["type"]["const"] = "a"; },
       "/properties/j/oneOf/1: a branch of a discriminated union has the tag \"a\" of branch 0 "
       "too"},
  };
  for (const auto& [edit, words] : cases) {
    const std::string why = CompileError(EditedUnion(edit));
    EXPECT_NE(why.find(words), std::string::npos) << why;
  }
}

TEST(JsonSchemaCompile, RefusesAUnionWhoseBranchLeadsBackToIt) {
  // The branch is the union itself (it names its own tag): validating would never end.
  const json self = json::parse(R"({"properties": {"j": {
    "type": "object", "discriminator": {"propertyName": "type"},
    "oneOf": [{"$ref": "#/properties/j"}],
    "properties": {"type": {"const": "a"}}, "required": ["type"]}}})");
  const std::string why = CompileError(self);
  EXPECT_NE(why.find("schema /properties/j: a branch leads back to this union"), std::string::npos)
      << why;
  // The same through a branch whose own $ref returns to the union.
  const json around = EditedUnion([](json& s) { s["$defs"]["a"]["$ref"] = "#/properties/j"; });
  EXPECT_NE(CompileError(around).find("leads back to this union"), std::string::npos)
      << CompileError(around);
}

TEST(JsonSchemaValidate, Const) {
  const JsonSchema text = MustCompile({{"const", "synthetic"}});
  EXPECT_EQ(Violations(text, "synthetic"), Strings{});
  EXPECT_EQ(Violations(text, "Synthetic"), Strings{" const"});
  EXPECT_EQ(Violations(text, 3), Strings{" const"});
  const std::vector<SchemaViolation> v = text.Validate("canopen");
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].ToString(), "(document) = \"canopen\": expected exactly \"synthetic\"");
  const JsonSchema number = MustCompile({{"const", 3}});
  EXPECT_EQ(Violations(number, 3.0), Strings{});  // the same number
  EXPECT_EQ(Violations(number, 3.5), Strings{" const"});
  const JsonSchema structured = MustCompile(json::parse(R"({"const": {"a": [1, null]}})"));
  EXPECT_EQ(Violations(structured, json::parse(R"({"a": [1, null]})")), Strings{});
  EXPECT_EQ(Violations(structured, json::parse(R"({"a": [1]})")), Strings{" const"});
  EXPECT_EQ(Violations(MustCompile({{"const", nullptr}}), nullptr), Strings{});
  EXPECT_EQ(Violations(MustCompile({{"const", nullptr}}), false), Strings{" const"});
}

TEST(JsonSchemaValidate, DiscriminatedUnionAppliesTheTaggedBranchAlone) {
  const JsonSchema schema = MustCompile(UnionSchema());
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": {"type": "a", "x": 1}})")), Strings{});
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": {"type": "b", "y": "s"}})")), Strings{});
  // A field of the other branch, a bad value and a missing key in the chosen one: that branch's
  // violations only.
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": {"type": "a", "y": "s"}})")),
            Strings{"/j/y additionalProperties"});
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": {"type": "a", "x": 5}})")),
            Strings{"/j/x maximum"});
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": {"type": "b"}})")), Strings{"/j/y required"});
  // Not an object: only the sibling keywords apply.
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": 5})")), Strings{"/j type"});
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": []})")), Strings{"/j type"});
}

TEST(JsonSchemaValidate, DiscriminatedUnionNamesAMissingOrUnknownTag) {
  const JsonSchema schema = MustCompile(UnionSchema());
  for (const char* instance : {R"({"j": {}})", R"({"j": {"type": 3, "x": 1}})"}) {
    const std::vector<SchemaViolation> v = schema.Validate(json::parse(instance));
    ASSERT_EQ(v.size(), 1u) << instance;
    EXPECT_EQ(v[0].instance_path, "/j");
    EXPECT_EQ(v[0].keyword, "discriminator");
    EXPECT_EQ(v[0].expected, "`type`, one of \"a\", \"b\"");
  }
  const std::vector<SchemaViolation> unknown =
      schema.Validate(json::parse(R"({"j": {"type": "c", "x": "not even a number"}})"));
  ASSERT_EQ(unknown.size(), 1u);
  EXPECT_EQ(unknown[0].instance_path, "/j/type");
  EXPECT_EQ(unknown[0].keyword, "discriminator");
  EXPECT_EQ(unknown[0].ToString(), "/j/type = \"c\": expected one of \"a\", \"b\"");
  // Names of Object.prototype are tags like any other (ajv looks them up in a plain object).
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": {"type": "toString"}})")),
            Strings{"/j/type discriminator"});
}

TEST(JsonSchemaValidate, DiscriminatedUnionKeepsItsSiblingKeywords) {
  const JsonSchema schema =
      MustCompile(EditedUnion([](json& s) { s["properties"]["j"]["required"] = {"z"}; }));
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": {"type": "a", "x": 9}})")),
            (Strings{"/j/z required", "/j/x maximum"}));
  EXPECT_EQ(Violations(schema, json::parse(R"({"j": {"type": "c"}})")),
            (Strings{"/j/z required", "/j/type discriminator"}));
  // A union validated on its own, through its schema pointer.
  EXPECT_EQ(Violations(MustCompile(UnionSchema()), json{{"type", "a"}}, "/properties/j"),
            Strings{});
}

// A conditional at /properties/c: "m": "p" picks $defs/p, anything else (or no "m") $defs/o.
json ConditionalSchema() {
  return json::parse(R"({
    "type": "object",
    "properties": {
      "c": {"type": "object",
            "if": {"type": "object", "properties": {"m": {"const": "p"}}, "required": ["m"]},
            "then": {"$ref": "#/$defs/p"}, "else": {"$ref": "#/$defs/o"}}
    },
    "$defs": {
      "p": {"type": "object", "properties": {"m": {"const": "p"}, "x": {"type": "number"}},
            "required": ["m", "x"], "additionalProperties": false},
      "o": {"type": "object",
            "properties": {"m": {"enum": ["o", "p"]}, "y": {"type": "number", "maximum": 3}},
            "required": ["y"], "additionalProperties": false}
    }})");
}

TEST(JsonSchemaValidate, ConditionalAppliesTheChosenBranchAloneAndSaysSoAtTheValue) {
  const JsonSchema schema = MustCompile(ConditionalSchema());
  EXPECT_EQ(Violations(schema, json::parse(R"({"c": {"m": "p", "x": 1}})")), Strings{});
  EXPECT_EQ(Violations(schema, json::parse(R"({"c": {"y": 1}})")), Strings{});
  EXPECT_EQ(Violations(schema, json::parse(R"({"c": {"m": "o", "y": 1}})")), Strings{});
  // The condition's own failures only choose; the chosen branch's are reported, then "if".
  EXPECT_EQ(Violations(schema, json::parse(R"({"c": {"m": "p", "y": 1}})")),
            (Strings{"/c/x required", "/c/y additionalProperties", "/c if"}));
  EXPECT_EQ(Violations(schema, json::parse(R"({"c": {"y": 5}})")),
            (Strings{"/c/y maximum", "/c if"}));
  EXPECT_EQ(Violations(schema, json::parse(R"({"c": {"m": "q", "y": 1}})")),
            (Strings{"/c/m enum", "/c if"}));
  EXPECT_EQ(Violations(schema, json::parse(R"({"c": 5})")),
            (Strings{"/c type", "/c type", "/c if"}));
  const std::vector<SchemaViolation> v = schema.Validate(json::parse(R"({"c": {"y": 5}})"));
  ASSERT_EQ(v.size(), 2u);
  EXPECT_EQ(v[1].expected, "the \"else\" schema its \"if\" chooses (#/$defs/o)");
}

TEST(JsonSchemaCompile, RefusesAConditionalWithoutItsPartsOrLeadingBackToItself) {
  EXPECT_EQ(CompileError(ConditionalSchema()), "");
  json lone_if = ConditionalSchema();
  lone_if["properties"]["c"].erase("then");
  lone_if["properties"]["c"].erase("else");
  EXPECT_NE(CompileError(lone_if).find("schema /properties/c: \"if\" needs \"then\" or \"else\""),
            std::string::npos)
      << CompileError(lone_if);
  json lone_then = ConditionalSchema();
  lone_then["properties"]["c"].erase("if");
  EXPECT_NE(CompileError(lone_then).find("\"then\" and \"else\" need \"if\""), std::string::npos)
      << CompileError(lone_then);
  json not_a_schema = ConditionalSchema();
  not_a_schema["properties"]["c"]["then"] = 3;
  EXPECT_NE(
      CompileError(not_a_schema).find("schema /properties/c/then: a schema must be an object"),
      std::string::npos)
      << CompileError(not_a_schema);
  json around = ConditionalSchema();
  around["properties"]["c"]["else"] = {{"$ref", "#/properties/c"}};
  EXPECT_NE(CompileError(around).find("leads back here"), std::string::npos)
      << CompileError(around);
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
    // The branches of a union: one that is only a $ref is walked where it is defined ($defs).
    if (node.contains("oneOf")) {
      for (size_t i = 0; i < node.at("oneOf").size(); ++i) {
        const json& branch = node.at("oneOf")[i];
        if (branch.size() == 1 && branch.contains("$ref")) continue;
        walk(branch, path + "/oneOf/" + std::to_string(i));
      }
    }
  };
  walk(document, "");
  EXPECT_EQ(problems, Strings{});
}

}  // namespace
}  // namespace rovdepth::config
