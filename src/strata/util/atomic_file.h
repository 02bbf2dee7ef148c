#pragma once
// Outputs are written to a temporary name beside the target and renamed into place, so a failure
// (or a crash) never leaves a partial file under the name the user asked for.
#include <filesystem>
#include <functional>
#include <string>

namespace strata {

/// Calls `write(tmp_path)`, then renames tmp_path to `path`.  If `write` throws, the temporary
/// file is removed and the exception propagates; `path` is untouched.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

/// Writes `text` to `path` atomically.
void write_text_atomically(const std::filesystem::path& path, const std::string& text);

}  // namespace strata
