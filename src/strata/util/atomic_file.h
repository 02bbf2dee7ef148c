#pragma once
// Outputs are written to a temporary name beside the target and renamed into place, so a failure
// (or a crash) never leaves a partial file under the name the user asked for.
#include <filesystem>
#include <functional>
#include <string>

namespace strata {

/// Throws InputError(path, reason) unless a file can be written at `path`: its folder exists, is
/// a folder and takes a new file (tried: a probe file is created and removed), and `path` is not
/// a folder.  Called before long work, so that a bad output name fails at once, and by
/// write_atomically.
void check_writable(const std::filesystem::path& path);

/// The same for an output folder that is created if missing: it is a folder that takes a new
/// file, or it does not exist and the folder above it does and takes a new file (the folders
/// above are never created: a mistyped path fails instead of making a new tree).
void check_writable_folder(const std::filesystem::path& dir);

/// Calls `write(tmp_path)`, then renames tmp_path to `path`.  If `write` throws, the temporary
/// file is removed and the exception propagates (an InputError naming the temporary file is
/// rethrown naming `path`); `path` is untouched.
void write_atomically(const std::filesystem::path& path,
                      const std::function<void(const std::filesystem::path& tmp)>& write);

/// Writes `text` to `path` atomically.
void write_text_atomically(const std::filesystem::path& path, const std::string& text);

}  // namespace strata
