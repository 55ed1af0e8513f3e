#include "config/json_schema.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <set>
#include <sstream>
#include <string_view>

namespace rovdepth::config {

using nlohmann::json;

namespace {

constexpr std::string_view kInstanceTypes[] = {"object",  "array",   "string", "number",
                                               "integer", "boolean", "null"};

bool IsInstanceTypeName(const json& name) {
  if (!name.is_string()) return false;
  for (std::string_view type : kInstanceTypes) {
    if (name.get_ref<const std::string&>() == type) return true;
  }
  return false;
}

bool IsNonNegativeInteger(const json& value) {
  return value.is_number_unsigned() || (value.is_number_integer() && value.get<int64_t>() >= 0);
}

// Where in the schema document a problem is, for Compile's messages.
std::string SchemaWhere(const std::string& schema_path) {
  return "schema " + (schema_path.empty() ? std::string("(root)") : schema_path);
}

// The JSON pointer a local "$ref" names, or nullopt when it is not local ("#" or "#/...").
std::optional<json::json_pointer> LocalRefPointer(const std::string& ref) {
  if (ref.empty() || ref[0] != '#') return std::nullopt;
  try {
    return json::json_pointer(ref.substr(1));
  } catch (const json::exception&) {
    return std::nullopt;
  }
}

// The object schema a "oneOf" branch stands for: the branch itself, or the schema its "$ref"
// names. Precondition: the branch passed CheckSchemaNode (a "$ref" in it resolves).
const json& BranchTarget(const json& branch, const json& document) {
  if (const auto ref = branch.find("$ref"); ref != branch.end()) {
    return document.at(*LocalRefPointer(ref->get<std::string>()));
  }
  return branch;
}

// The tag that selects `branch` of a discriminated union: its properties[tag_name].const.
// Precondition: the union passed CheckDiscriminatedUnion.
const std::string& BranchTag(const json& branch, const std::string& tag_name,
                             const json& document) {
  return BranchTarget(branch, document)
      .at("properties")
      .at(tag_name)
      .at("const")
      .get_ref<const std::string&>();
}

// Whether following the schemas that apply to the same value as `node` (its "$ref" target and
// its "oneOf" branches) from `node` comes back to a schema already on the way: then Validate
// would never end, as nothing of the instance is used up on the way. `on_path` and `finished`
// hold the nodes being followed and those known to lead to no such cycle.
bool LeadsBackInPlace(const json& node, const json& document, std::set<const json*>& on_path,
                      std::set<const json*>& finished) {
  if (!node.is_object() || finished.count(&node) != 0) return false;
  if (!on_path.insert(&node).second) return true;
  std::vector<const json*> next;
  if (const auto ref = node.find("$ref"); ref != node.end() && ref->is_string()) {
    const auto pointer = LocalRefPointer(ref->get<std::string>());
    if (pointer && document.contains(*pointer)) next.push_back(&document.at(*pointer));
  }
  if (const auto branches = node.find("oneOf"); branches != node.end() && branches->is_array()) {
    for (const json& branch : *branches) next.push_back(&branch);
  }
  for (const char* keyword : {"if", "then", "else"}) {
    if (const auto child = node.find(keyword); child != node.end()) next.push_back(&*child);
  }
  for (const json* child : next) {
    if (LeadsBackInPlace(*child, document, on_path, finished)) return true;
  }
  on_path.erase(&node);
  finished.insert(&node);
  return false;
}

// "oneOf" and "discriminator" are supported only together, as OpenAPI and ajv define them:
// each branch an object schema (or a "$ref" to one, nothing but an annotation beside it)
// whose properties[propertyName] has a string "const", distinct across the branches, and whose
// "required" lists propertyName. The keywords' own shapes were checked in CheckSchemaNode.
std::optional<std::string> CheckDiscriminatedUnion(const json& node, const std::string& path,
                                                   const json& document) {
  const bool has_one_of = node.contains("oneOf");
  const bool has_discriminator = node.contains("discriminator");
  if (!has_one_of && !has_discriminator) return std::nullopt;
  if (!has_discriminator) {
    return SchemaWhere(path) +
           ": \"oneOf\" is supported only with a \"discriminator\" beside it (a discriminated "
           "union)";
  }
  if (!has_one_of) {
    return SchemaWhere(path) + ": \"discriminator\" needs \"oneOf\" beside it";
  }
  const std::string tag_name = node.at("discriminator").at("propertyName").get<std::string>();
  std::vector<std::string> tags;
  const json& branches = node.at("oneOf");
  for (size_t i = 0; i < branches.size(); ++i) {
    const json& branch = branches[i];
    const std::string branch_path = JsonPointerAppend(path, "oneOf") + "/" + std::to_string(i);
    const std::string where = SchemaWhere(branch_path) + ": a branch of a discriminated union ";
    if (branch.contains("$ref")) {
      for (const auto& [keyword, value] : branch.items()) {
        if (keyword != "$ref" && keyword != "title" && keyword != "description") {
          return where +
                 "is either an object schema or a \"$ref\" to one, with nothing but "
                 "\"title\" or \"description\" beside it; found \"" +
                 keyword + "\"";
        }
      }
    }
    const json& target = BranchTarget(branch, document);
    const std::string target_path =
        branch.contains("$ref") ? branch.at("$ref").get<std::string>() : branch_path;
    const std::string target_where = where + "(" + target_path + ") ";
    if (target.value("type", json()) != "object") {
      return target_where + "must say \"type\": \"object\"";
    }
    const auto properties = target.find("properties");
    if (properties == target.end() || !properties->is_object() || !properties->contains(tag_name)) {
      return target_where + "must have \"properties\" / \"" + tag_name + "\" (the tag)";
    }
    const json& tag_schema = properties->at(tag_name);
    if (!tag_schema.is_object() || !tag_schema.contains("const") ||
        !tag_schema.at("const").is_string()) {
      return target_where + "must give its tag \"" + tag_name + "\" a string \"const\"";
    }
    const auto required = target.find("required");
    if (required == target.end() || !required->is_array() ||
        std::find(required->begin(), required->end(), json(tag_name)) == required->end()) {
      return target_where + "must list its tag \"" + tag_name + "\" in \"required\"";
    }
    const std::string tag = tag_schema.at("const").get<std::string>();
    for (size_t j = 0; j < tags.size(); ++j) {
      if (tags[j] == tag) {
        return where + "has the tag " + json(tag).dump() + " of branch " + std::to_string(j) +
               " too: expected a distinct \"const\" for each branch";
      }
    }
    tags.push_back(tag);
  }
  std::set<const json*> on_path, finished;
  if (LeadsBackInPlace(node, document, on_path, finished)) {
    return SchemaWhere(path) +
           ": a branch leads back to this union through \"$ref\" or \"oneOf\" (validating "
           "would never end)";
  }
  return std::nullopt;
}

// "if" needs "then" or "else" beside it, and they need "if" (ajv's strict mode says the same),
// and none of the three may lead back to the node itself.
std::optional<std::string> CheckConditional(const json& node, const std::string& path,
                                            const json& document) {
  const bool has_if = node.contains("if");
  const bool has_branch = node.contains("then") || node.contains("else");
  if (!has_if && !has_branch) return std::nullopt;
  if (!has_if) return SchemaWhere(path) + ": \"then\" and \"else\" need \"if\" beside them";
  if (!has_branch) return SchemaWhere(path) + ": \"if\" needs \"then\" or \"else\" beside it";
  std::set<const json*> on_path, finished;
  if (LeadsBackInPlace(node, document, on_path, finished)) {
    return SchemaWhere(path) +
           ": \"if\", \"then\" or \"else\" leads back here through \"$ref\" (validating would "
           "never end)";
  }
  return std::nullopt;
}

// What Compile's walk has seen: the pointers of the schemas it checked, and every "$ref"
// (where it is written, the pointer it names), so that a reference to anything else (a
// "default" value, the "$defs" object itself) can be refused: Validate trusts every schema it
// reaches to have been checked.
struct SchemaWalk {
  std::set<std::string> checked;
  std::vector<std::pair<std::string, std::string>> references;
};

// Compile-time check of one schema object and everything below it.
std::optional<std::string> CheckSchemaNode(const json& node, const std::string& path,
                                           const json& document, SchemaWalk& walk) {
  if (!node.is_object()) {
    return SchemaWhere(path) + ": a schema must be an object here, got " + node.dump();
  }
  walk.checked.insert(path);
  for (const auto& [keyword, value] : node.items()) {
    const std::string where = SchemaWhere(path) + ": \"" + keyword + "\" ";
    if (keyword == "$schema" || keyword == "$id" || keyword == "title" ||
        keyword == "description") {
      if (!value.is_string()) return where + "must be a string";
    } else if (keyword == "default") {
      // An annotation (the value taken when the key is omitted); validation ignores it.
    } else if (keyword == "$defs" || keyword == "properties") {
      if (!value.is_object()) return where + "must be an object of schemas";
      for (const auto& [name, child] : value.items()) {
        const std::string child_path = JsonPointerAppend(JsonPointerAppend(path, keyword), name);
        if (auto why = CheckSchemaNode(child, child_path, document, walk)) return why;
      }
    } else if (keyword == "$ref") {
      if (!value.is_string()) return where + "must be a string";
      const auto pointer = LocalRefPointer(value.get<std::string>());
      if (!pointer) return where + "must be a local reference \"#/...\", got " + value.dump();
      if (!document.contains(*pointer) || !document.at(*pointer).is_object()) {
        return where + value.dump() + " does not name a schema in this document";
      }
      walk.references.emplace_back(where + value.dump(), pointer->to_string());
      // A chain of references that returns to itself would never finish validating.
      std::set<std::string> seen = {path};
      const json* target = &node;
      while (target->contains("$ref")) {
        const std::string ref = target->at("$ref").get<std::string>();
        const auto target_pointer = LocalRefPointer(ref);
        if (!target_pointer || !document.contains(*target_pointer)) break;  // reported elsewhere
        if (!seen.insert(target_pointer->to_string()).second) {
          return where + "starts a cycle of references through " + ref;
        }
        target = &document.at(*target_pointer);
      }
    } else if (keyword == "type") {
      if (value.is_array()) {
        if (value.empty()) return where + "must not be an empty list";
        std::set<std::string> names;
        for (const json& name : value) {
          if (!IsInstanceTypeName(name)) return where + "lists an unknown type " + name.dump();
          if (!names.insert(name.get<std::string>()).second) {
            return where + "lists " + name.dump() + " twice";
          }
        }
      } else if (!IsInstanceTypeName(value)) {
        return where + "names an unknown type " + value.dump();
      }
    } else if (keyword == "required") {
      if (!value.is_array()) return where + "must be a list of key names";
      std::set<std::string> names;
      for (const json& name : value) {
        if (!name.is_string()) return where + "must list strings, got " + name.dump();
        if (!names.insert(name.get<std::string>()).second) {
          return where + "lists " + name.dump() + " twice";
        }
      }
    } else if (keyword == "additionalProperties") {
      if (!value.is_boolean()) return where + "must be true or false (schemas are not supported)";
    } else if (keyword == "items") {
      if (auto why = CheckSchemaNode(value, JsonPointerAppend(path, "items"), document, walk)) {
        return why;
      }
    } else if (keyword == "minItems" || keyword == "maxItems" || keyword == "minLength") {
      if (!IsNonNegativeInteger(value)) return where + "must be a non-negative integer";
    } else if (keyword == "minimum" || keyword == "maximum" || keyword == "exclusiveMinimum" ||
               keyword == "exclusiveMaximum") {
      if (!value.is_number()) return where + "must be a number";
    } else if (keyword == "enum") {
      if (!value.is_array() || value.empty()) return where + "must be a non-empty list";
    } else if (keyword == "const") {
      // Any JSON value: the instance must equal it.
    } else if (keyword == "oneOf") {
      if (!value.is_array() || value.empty()) return where + "must be a non-empty list of schemas";
      for (size_t i = 0; i < value.size(); ++i) {
        const std::string branch_path = JsonPointerAppend(path, "oneOf") + "/" + std::to_string(i);
        if (auto why = CheckSchemaNode(value[i], branch_path, document, walk)) return why;
      }
    } else if (keyword == "if" || keyword == "then" || keyword == "else") {
      if (auto why = CheckSchemaNode(value, JsonPointerAppend(path, keyword), document, walk)) {
        return why;
      }
    } else if (keyword == "discriminator") {
      if (!value.is_object()) return where + "must be an object {\"propertyName\": ...}";
      for (const auto& [key, setting] : value.items()) {
        if (key == "propertyName") {
          if (!setting.is_string() || setting.get_ref<const std::string&>().empty()) {
            return where + "needs \"propertyName\": a non-empty string";
          }
        } else if (key == "mapping") {
          return where +
                 "has \"mapping\", which is not supported: each branch names its own "
                 "tag with a \"const\"";
        } else {
          return where + "has an unknown setting \"" + key + "\"";
        }
      }
      if (!value.contains("propertyName")) return where + "needs \"propertyName\"";
    } else {
      return SchemaWhere(path) + ": unknown keyword \"" + keyword +
             "\" (this validator supports only the subset listed in config/json_schema.h)";
    }
  }
  if (auto why = CheckDiscriminatedUnion(node, path, document)) return why;
  if (auto why = CheckConditional(node, path, document)) return why;
  // With no additional properties allowed, a required key missing from "properties" could
  // never be satisfied.
  if (node.contains("required") && node.value("additionalProperties", true) == false) {
    for (const json& name : node.at("required")) {
      const std::string key = name.get<std::string>();
      if (!node.contains("properties") || !node.at("properties").contains(key)) {
        return SchemaWhere(path) + ": requires \"" + key +
               "\" but does not allow it (missing from \"properties\")";
      }
    }
  }
  return std::nullopt;
}

std::string TypeWords(const std::string& type) {
  if (type == "object") return "an object";
  if (type == "array") return "an array";
  if (type == "string") return "a string";
  if (type == "number") return "a number";
  if (type == "integer") return "an integer";
  if (type == "boolean") return "true or false";
  return "null";
}

bool HasType(const json& instance, const std::string& type) {
  if (type == "object") return instance.is_object();
  if (type == "array") return instance.is_array();
  if (type == "string") return instance.is_string();
  if (type == "number") return instance.is_number();
  if (type == "boolean") return instance.is_boolean();
  if (type == "null") return instance.is_null();
  assert(type == "integer");
  if (instance.is_number_integer()) return true;  // signed and unsigned
  if (!instance.is_number_float()) return false;
  const double value = instance.get<double>();
  return std::isfinite(value) && std::floor(value) == value;  // 5.0 is an integer too
}

// Compact JSON of a value for a message, cut (at a UTF-8 character boundary) when long.
std::string ShortDump(const json& value) {
  constexpr size_t kMaxChars = 80;
  std::string text = value.dump();
  if (text.size() <= kMaxChars) return text;
  size_t cut = kMaxChars - 3;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;
  return text.substr(0, cut) + "...";
}

std::string NumberText(const json& number) { return number.dump(); }

size_t CodePointCount(const std::string& utf8) {
  size_t count = 0;
  for (unsigned char byte : utf8) count += (byte & 0xC0) != 0x80;
  return count;
}

}  // namespace

std::string JsonPointerAppend(const std::string& pointer, const std::string& key) {
  std::string out = pointer + "/";
  for (char c : key) {
    if (c == '~') {
      out += "~0";
    } else if (c == '/') {
      out += "~1";
    } else {
      out += c;
    }
  }
  return out;
}

std::string SchemaViolation::ToString() const {
  const std::string where = instance_path.empty() ? std::string("(document)") : instance_path;
  if (keyword == "required") return where + " is missing: expected " + expected;
  return where + " = " + value + ": expected " + expected;
}

std::variant<JsonSchema, std::string> JsonSchema::Compile(json document) {
  SchemaWalk walk;
  if (auto why = CheckSchemaNode(document, "", document, walk)) return *why;
  for (const auto& [where, target] : walk.references) {
    if (walk.checked.count(target) == 0) {
      return where +
             " names no schema position (a schema under \"properties\", \"$defs\", "
             "\"items\", \"oneOf\", \"if\", \"then\" or \"else\", or the root)";
    }
  }
  return JsonSchema(std::move(document));
}

bool JsonSchema::HasSchemaAt(const std::string& schema_pointer) const {
  try {
    const json::json_pointer pointer(schema_pointer);
    return document_.contains(pointer) && document_.at(pointer).is_object();
  } catch (const json::exception&) {
    return false;
  }
}

std::vector<SchemaViolation> JsonSchema::Validate(const json& instance,
                                                  const std::string& schema_pointer) const {
  assert(HasSchemaAt(schema_pointer));
  std::vector<SchemaViolation> violations;
  ValidateNode(document_.at(json::json_pointer(schema_pointer)), instance, "", violations);
  return violations;
}

void JsonSchema::ValidateNode(const json& schema, const json& instance,
                              const std::string& instance_path,
                              std::vector<SchemaViolation>& out) const {
  const auto violation = [&](std::string path, const char* keyword, std::string expected) {
    out.push_back(
        SchemaViolation{std::move(path), keyword, ShortDump(instance), std::move(expected)});
  };

  if (const auto ref = schema.find("$ref"); ref != schema.end()) {
    // Compile made sure it is local and resolves.
    ValidateNode(document_.at(*LocalRefPointer(ref->get<std::string>())), instance, instance_path,
                 out);
  }

  if (const auto type = schema.find("type"); type != schema.end()) {
    std::vector<std::string> allowed;
    if (type->is_array()) {
      for (const json& name : *type) allowed.push_back(name.get<std::string>());
    } else {
      allowed.push_back(type->get<std::string>());
    }
    bool matches = false;
    for (const std::string& name : allowed) matches = matches || HasType(instance, name);
    if (!matches) {
      std::string words;
      for (size_t i = 0; i < allowed.size(); ++i) {
        words += (i == 0 ? "" : " or ") + TypeWords(allowed[i]);
      }
      violation(instance_path, "type", words);
    }
  }

  if (const auto values = schema.find("enum"); values != schema.end()) {
    bool listed = false;
    for (const json& value : *values) listed = listed || value == instance;
    if (!listed) {
      std::string words = "one of ";
      for (size_t i = 0; i < values->size(); ++i) {
        words += (i == 0 ? "" : ", ") + values->at(i).dump();
      }
      violation(instance_path, "enum", words);
    }
  }

  if (const auto value = schema.find("const"); value != schema.end() && *value != instance) {
    violation(instance_path, "const", "exactly " + ShortDump(*value));
  }

  if (instance.is_number()) {
    const double value = instance.get<double>();
    if (const auto bound = schema.find("minimum");
        bound != schema.end() && !(value >= bound->get<double>())) {
      violation(instance_path, "minimum", "at least " + NumberText(*bound));
    }
    if (const auto bound = schema.find("maximum");
        bound != schema.end() && !(value <= bound->get<double>())) {
      violation(instance_path, "maximum", "at most " + NumberText(*bound));
    }
    if (const auto bound = schema.find("exclusiveMinimum");
        bound != schema.end() && !(value > bound->get<double>())) {
      violation(instance_path, "exclusiveMinimum", "more than " + NumberText(*bound));
    }
    if (const auto bound = schema.find("exclusiveMaximum");
        bound != schema.end() && !(value < bound->get<double>())) {
      violation(instance_path, "exclusiveMaximum", "less than " + NumberText(*bound));
    }
  }

  if (instance.is_string()) {
    if (const auto bound = schema.find("minLength");
        bound != schema.end() &&
        CodePointCount(instance.get_ref<const std::string&>()) < bound->get<size_t>()) {
      violation(instance_path, "minLength", "at least " + bound->dump() + " character(s)");
    }
  }

  if (instance.is_array()) {
    if (const auto bound = schema.find("minItems");
        bound != schema.end() && instance.size() < bound->get<size_t>()) {
      violation(instance_path, "minItems", "at least " + bound->dump() + " item(s)");
    }
    if (const auto bound = schema.find("maxItems");
        bound != schema.end() && instance.size() > bound->get<size_t>()) {
      violation(instance_path, "maxItems", "at most " + bound->dump() + " item(s)");
    }
    if (const auto items = schema.find("items"); items != schema.end()) {
      for (size_t i = 0; i < instance.size(); ++i) {
        ValidateNode(*items, instance[i], instance_path + "/" + std::to_string(i), out);
      }
    }
  }

  if (instance.is_object()) {
    if (const auto required = schema.find("required"); required != schema.end()) {
      for (const json& name : *required) {
        const std::string& key = name.get_ref<const std::string&>();
        if (!instance.contains(key)) {
          out.push_back(SchemaViolation{JsonPointerAppend(instance_path, key), "required", "",
                                        "a value (this key is required)"});
        }
      }
    }
    const auto properties = schema.find("properties");
    const bool closed = schema.value("additionalProperties", true) == false;
    for (const auto& [key, value] : instance.items()) {
      const std::string path = JsonPointerAppend(instance_path, key);
      if (properties != schema.end() && properties->contains(key)) {
        ValidateNode(properties->at(key), value, path, out);
      } else if (closed) {
        std::string allowed;
        if (properties != schema.end()) {
          for (auto property = properties->begin(); property != properties->end(); ++property) {
            allowed += (allowed.empty() ? "" : ", ") + property.key();
          }
        }
        out.push_back(SchemaViolation{
            path, "additionalProperties", ShortDump(value),
            "no such key here (allowed: " + (allowed.empty() ? "none" : allowed) + ")"});
      }
    }
    if (schema.contains("discriminator")) ValidateUnion(schema, instance, instance_path, out);
  }

  if (const auto condition = schema.find("if"); condition != schema.end()) {
    // The condition's own violations only choose; the chosen branch's are reported, with one
    // "if" violation at the value, as ajv reports a failed conditional.
    std::vector<SchemaViolation> unused;
    ValidateNode(*condition, instance, instance_path, unused);
    const char* chosen = unused.empty() ? "then" : "else";
    if (const auto branch = schema.find(chosen); branch != schema.end()) {
      const size_t before = out.size();
      ValidateNode(*branch, instance, instance_path, out);
      if (out.size() > before) {
        std::string expected = std::string("the \"") + chosen + "\" schema its \"if\" chooses";
        if (branch->contains("$ref"))
          expected += " (" + branch->at("$ref").get<std::string>() + ")";
        violation(instance_path, "if", expected);
      }
    }
  }
}

void JsonSchema::ValidateUnion(const json& schema, const json& instance,
                               const std::string& instance_path,
                               std::vector<SchemaViolation>& out) const {
  // Compile made sure of "oneOf" beside it, a string const per branch and distinct tags.
  const std::string& tag_name =
      schema.at("discriminator").at("propertyName").get_ref<const std::string&>();
  const json& branches = schema.at("oneOf");
  std::string tags = "one of ";
  for (size_t i = 0; i < branches.size(); ++i) {
    tags += (i == 0 ? "" : ", ") + json(BranchTag(branches[i], tag_name, document_)).dump();
  }
  const auto tag = instance.find(tag_name);
  if (tag == instance.end() || !tag->is_string()) {
    out.push_back(SchemaViolation{instance_path, "discriminator", ShortDump(instance),
                                  "`" + tag_name + "`, " + tags});
    return;
  }
  for (const json& branch : branches) {
    if (BranchTag(branch, tag_name, document_) == tag->get_ref<const std::string&>()) {
      ValidateNode(branch, instance, instance_path, out);  // that branch alone
      return;
    }
  }
  out.push_back(SchemaViolation{JsonPointerAppend(instance_path, tag_name), "discriminator",
                                ShortDump(*tag), tags});
}

}  // namespace rovdepth::config
