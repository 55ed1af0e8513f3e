// Validates one JSON file against a schema with our validator and prints the violations as JSON,
// so that the node test can compare them with ajv's.
//   config_schema_check SCHEMA.json SCHEMA_POINTER INSTANCE.json
// stdout: [{"path": "/matcher/elas/beta", "keyword": "maximum", "message": "..."}, ...]
// Exit: 0 valid, 1 violations, 2 unusable arguments, files or schema.

#include <cstdio>
#include <fstream>
#include <iostream>
#include <variant>

#include "config/json_schema.h"

namespace {

bool ReadJson(const char* file, nlohmann::json& out) {
  std::ifstream in(file);
  if (!in) {
    std::cerr << "cannot open " << file << "\n";
    return false;
  }
  try {
    out = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& error) {
    std::cerr << file << ": " << error.what() << "\n";
    return false;
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::cerr << "usage: " << argv[0] << " SCHEMA.json SCHEMA_POINTER INSTANCE.json\n";
    return 2;
  }
  nlohmann::json schema_document, instance;
  if (!ReadJson(argv[1], schema_document) || !ReadJson(argv[3], instance)) return 2;
  auto compiled = rovdepth::config::JsonSchema::Compile(std::move(schema_document));
  if (const auto* why = std::get_if<std::string>(&compiled)) {
    std::cerr << argv[1] << ": " << *why << "\n";
    return 2;
  }
  const auto& schema = std::get<rovdepth::config::JsonSchema>(compiled);
  if (!schema.HasSchemaAt(argv[2])) {
    std::cerr << argv[1] << " has no schema at \"" << argv[2] << "\"\n";
    return 2;
  }
  nlohmann::json out = nlohmann::json::array();
  for (const auto& violation : schema.Validate(instance, argv[2])) {
    out.push_back({{"path", violation.instance_path},
                   {"keyword", violation.keyword},
                   {"message", violation.ToString()}});
  }
  std::cout << out.dump(1) << "\n";
  return out.empty() ? 0 : 1;
}
