#include "support/support.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>

#include "strata/util/error.h"
#include "strata/volume/classify.h"

namespace strata::test {

std::filesystem::path shared_data() { return STRATA_SHARED_DATA; }

void expect_read_error(const std::filesystem::path& p, const std::string& names,
                       const std::string& reason, const ReadOptions& opt) {
  try {
    read_volume(p, opt);
    ADD_FAILURE() << p << " was read without error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
    EXPECT_NE(what.find(names), std::string::npos) << "expected " << names << " in: " << what;
    EXPECT_NE(what.find(reason), std::string::npos) << "expected \"" << reason << "\" in: " << what;
  }
}

bool shared_data_present() { return std::filesystem::is_directory(shared_data()); }

ScratchDir::ScratchDir() {
  static std::atomic<int> counter{0};
  const char* base = std::getenv("STRATA_TEST_TMP");
  std::filesystem::path root = base ? base : std::filesystem::temp_directory_path();
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = info ? std::string(info->test_suite_name()) + "." + info->name() : "scratch";
  for (char& c : name)
    if (c == '/') c = '_';
  path_ = root / (name + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  std::filesystem::remove_all(path_);
  std::filesystem::create_directories(path_);
}

ScratchDir::~ScratchDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::size_t line_count(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// Built with append: GCC 12 warns falsely (-Wrestrict) on "'" + s + "'".
std::string quoted(const std::filesystem::path& p) {
  std::string s(1, '\'');
  s.append(p.string());
  s.push_back('\'');
  return s;
}

CliResult run_cli(const std::string& args) {
  ScratchDir tmp;
  const auto out = tmp / "stdout", err = tmp / "stderr";
  const std::string cmd = std::string("'") + STRATA_CLI + "' " + args + " >'" + out.string() +
                          "' 2>'" + err.string() + "' </dev/null";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = read_file(out);
  r.err = read_file(err);
  return r;
}

Mask phantom_mask(PhantomKind kind, int size, nlohmann::json* facts) {
  const Phantom p = make_phantom(kind, {.size = size});
  if (facts) *facts = p.facts;
  return classify(Volume{p.volume}, parse_spec("iso:500"));
}

void write_file(const std::filesystem::path& p, const std::string& bytes) {
  std::ofstream f(p, std::ios::binary);
  f << bytes;
}

std::string read_file(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

}  // namespace strata::test
