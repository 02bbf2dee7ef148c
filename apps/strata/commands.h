#pragma once
// The subcommands of the strata tool.  Each registers itself on the app and returns the function
// that runs it; errors are thrown (strata::InputError -> exit 2) and handled once in main().
#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace strata::cli {

struct Globals {
  bool quiet = false;  ///< no progress bars
};

using Run = std::function<int()>;

Run add_info(CLI::App& app, const Globals& g);
Run add_phantom(CLI::App& app, const Globals& g);
Run add_classify(CLI::App& app, const Globals& g);
Run add_skeleton(CLI::App& app, const Globals& g);
Run add_cut(CLI::App& app, const Globals& g);
Run add_parametrize(CLI::App& app, const Globals& g);
Run add_render(CLI::App& app, const Globals& g);
Run add_demo(CLI::App& app, const Globals& g);
Run add_view(CLI::App& app, const Globals& g);
Run add_eval(CLI::App& app, const Globals& g);

/// "; did you mean --downsample?" for the first argument in `argv` that looks like a long option
/// that neither `sub` nor the tool has and is within two edits of one `sub` has; "" otherwise.
std::string option_hint(const CLI::App& sub, int argc, const char* const* argv);

}  // namespace strata::cli
