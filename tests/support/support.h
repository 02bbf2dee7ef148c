#pragma once
// Helpers shared by the tests: where the real data lives, scratch directories, running the CLI.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "strata/volume/grid.h"
#include "strata/volume/io.h"
#include "strata/volume/phantom.h"

namespace strata::test {

/// ../shared/data from the project's root.
std::filesystem::path shared_data();

/// Skips the current test when the shared data folder is absent, but fails it under CI=true
/// (see ../shared/data/MANIFEST.md).  Use as:  STRATA_REQUIRE_SHARED_DATA();
bool shared_data_present();
#define STRATA_REQUIRE_SHARED_DATA()                                              \
  do {                                                                            \
    if (!::strata::test::shared_data_present()) {                                 \
      if (std::getenv("CI") && std::string(std::getenv("CI")) == "true")          \
        FAIL() << "shared data missing at " << ::strata::test::shared_data();     \
      GTEST_SKIP() << "shared data missing at " << ::strata::test::shared_data(); \
    }                                                                             \
  } while (0)

/// A fresh empty directory for the current test, removed by the destructor.
class ScratchDir {
 public:
  ScratchDir();
  ~ScratchDir();
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

struct CliResult {
  int exit_code = -1;
  std::string out;  ///< stdout
  std::string err;  ///< stderr
};

/// Newlines in `s`: the CLI's errors are one line.
std::size_t line_count(const std::string& s);

/// Shell-quotes a path for run_cli.
std::string quoted(const std::filesystem::path& p);

/// Runs the strata command-line tool with `args` (a shell-quoted argument string).
CliResult run_cli(const std::string& args);

/// The outer mask (isovalue 500) of a phantom of `size`^3; its facts JSON into `facts` if given.
Mask phantom_mask(PhantomKind kind, int size, nlohmann::json* facts = nullptr);

/// read_volume(p, opt) throws an InputError whose message is one line and contains both `names`
/// (the file or folder it blames) and `reason`; a gtest failure otherwise.
void expect_read_error(const std::filesystem::path& p, const std::string& names,
                       const std::string& reason, const ReadOptions& opt = {});

/// Writes bytes to a file.
void write_file(const std::filesystem::path& p, const std::string& bytes);
std::string read_file(const std::filesystem::path& p);

}  // namespace strata::test
