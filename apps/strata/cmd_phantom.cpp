#include "commands.h"
namespace strata::cli {
Run add_phantom(CLI::App& app, const Globals&) {
  app.add_subcommand("phantom", "Synthetic volumes with known answers");
  return [] { return 2; };
}
}  // namespace strata::cli
