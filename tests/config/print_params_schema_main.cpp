// Writes the REST parameter schema (GET /api/v1/params/schema, config::ParamsSchema) of a
// config file to stdout, so that a person can read it without a running server:
//   print_params_schema CONFIG.json
// `ninja -C build params-schema` writes build/params.schema.json for config/synthetic-dive.json.
// The schema depends on the config only through the kinds of source and joints it uses.
// Exit: 0, or 2 with a message on stderr when the config does not load.

#include <iostream>

#include "config/parameter_registry.h"
#include "config/rovdepth_config.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: " << argv[0] << " CONFIG.json\n";
    return 2;
  }
  const rovdepth::config::LoadResult loaded = rovdepth::config::LoadConfig(argv[1]);
  if (!loaded.ok()) {
    std::cerr << loaded.error << "\n";
    return 2;
  }
  // The params document: the effective config, the arm inline (as GET /api/v1/params).
  std::cout << rovdepth::config::ParamsSchema(rovdepth::config::ToJson(*loaded.config)).dump(2)
            << "\n";
  return 0;
}
