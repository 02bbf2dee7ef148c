#include "strata/util/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <system_error>

#include "strata/util/error.h"

namespace strata {

namespace fs = std::filesystem;

namespace {

/// Why `dir` cannot take a new file, or "" when it can: tried with a probe file, since
/// permissions alone do not say (root may write anywhere but in /sys or a read-only mount).
std::string folder_problem(const fs::path& dir) {
  std::error_code ec;
  if (!fs::exists(dir, ec)) return "does not exist";
  if (!fs::is_directory(dir, ec)) return "is not a folder";
  // A name no file has: another process of this PID (a container's) may have left a probe.
  for (int attempt = 0; attempt < 16; ++attempt) {
    const fs::path probe =
        dir / (".tmp-" + std::to_string(::getpid()) + "-probe-" + std::to_string(attempt));
    const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0600);
    if (fd < 0 && errno == EEXIST) continue;
    if (fd < 0) return std::string("takes no new file (") + std::strerror(errno) + ")";
    ::close(fd);
    ::unlink(probe.c_str());
    return "";
  }
  return "";  // 16 probes there: files are made in it
}

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t at = s.find(from); !from.empty() && at != std::string::npos;
       at = s.find(from, at + to.size()))
    s.replace(at, from.size(), to);
  return s;
}

}  // namespace

void check_writable(const fs::path& path) {
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(path.string(), "is a directory");
  if (!path.has_filename()) throw InputError(path.string(), "names a folder, not a file");
  const std::string why = folder_problem(dir);
  if (!why.empty()) throw InputError(path.string(), "its folder " + dir.string() + " " + why);
}

void check_writable_folder(const fs::path& dir) {
  std::error_code ec;
  fs::path at = dir.empty() ? fs::path(".") : dir.lexically_normal();
  if (!at.empty() && at.filename().empty()) at = at.parent_path();  // "out/" -> "out"
  if (at.empty()) at = ".";
  if (fs::exists(at, ec)) {
    if (!fs::is_directory(at, ec)) throw InputError(dir.string(), "exists and is not a folder");
    const std::string why = folder_problem(at);
    if (!why.empty()) throw InputError(dir.string(), "the folder " + why);
    return;
  }
  // Created, but not the folders above it: a mistyped path (/data/sacn/out) is an error, not a
  // new tree.
  const fs::path parent = at.has_parent_path() ? at.parent_path() : fs::path(".");
  const std::string why = folder_problem(parent);
  if (!why.empty()) throw InputError(dir.string(), "its folder " + parent.string() + " " + why);
}

void write_atomically(const fs::path& path, const std::function<void(const fs::path& tmp)>& write) {
  check_writable(path);
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  // The temporary keeps the real extension last so that extension-driven writers still work.
  const fs::path tmp =
      dir / (".tmp-" + std::to_string(::getpid()) + "-" + path.filename().string());
  std::error_code ec;
  try {
    write(tmp);
  } catch (const InputError& e) {
    fs::remove(tmp, ec);
    // The user named `path`: a writer's message about the temporary name is about it.
    if (e.subject() == tmp.string() || e.reason().find(tmp.string()) != std::string::npos)
      throw InputError(path.string(), replaced(e.reason(), tmp.string(), path.string()));
    throw;
  } catch (...) {
    fs::remove(tmp, ec);
    throw;
  }
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(path.string(), "cannot rename temporary output into place: " + ec.message());
  }
}

void write_text_atomically(const fs::path& path, const std::string& text) {
  write_atomically(path, [&](const fs::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.flush();
    if (!out) throw InputError(path.string(), "cannot write");
  });
}

}  // namespace strata
