#include "strata/util/atomic_file.h"

#include <unistd.h>

#include <fstream>
#include <system_error>

#include "strata/util/error.h"

namespace strata {

void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write) {
  namespace fs = std::filesystem;
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw InputError(path.string(), "output directory " + dir.string() + " does not exist");
  if (fs::is_directory(path, ec)) throw InputError(path.string(), "is a directory");
  // The temporary keeps the real extension last so that extension-driven writers still work.
  const fs::path tmp =
      dir / (".tmp-" + std::to_string(::getpid()) + "-" + path.filename().string());
  try {
    write(tmp);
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

void write_text_atomically(const std::filesystem::path& path, const std::string& text) {
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    std::ofstream out(tmp, std::ios::binary);
    out << text;
    out.flush();
    if (!out) throw InputError(path.string(), "cannot write");
  });
}

}  // namespace strata
