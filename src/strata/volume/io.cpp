#include "strata/volume/io.h"

#include <algorithm>
#include <cstring>
#include <fstream>

#include "strata/util/atomic_file.h"
#include "strata/util/error.h"

namespace strata {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string name_of(const fs::path& p) { return lower(p.filename().string()); }

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string human_bytes(std::size_t b) {
  char buf[64];
  const double g = static_cast<double>(b) / (1024.0 * 1024.0 * 1024.0);
  if (g >= 1.0)
    std::snprintf(buf, sizeof buf, "%.1f GiB", g);
  else
    std::snprintf(buf, sizeof buf, "%.1f MiB", static_cast<double>(b) / (1024.0 * 1024.0));
  return buf;
}

}  // namespace

std::string_view to_string(FileFormat f) {
  switch (f) {
    case FileFormat::nrrd:
      return "NRRD";
    case FileFormat::metaimage:
      return "MetaImage";
    case FileFormat::nifti:
      return "NIfTI-1";
    case FileFormat::dicom:
      return "DICOM";
  }
  return "unknown";
}

std::size_t available_memory_bytes() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  std::size_t kb = 0;
  std::string unit;
  while (in >> key >> kb >> unit)
    if (key == "MemAvailable:") return kb * 1024;
  return static_cast<std::size_t>(1) << 62;
}

void check_fits_in_memory(const fs::path& path, std::size_t bytes, const ReadOptions& opt) {
  const std::size_t limit = opt.max_bytes ? opt.max_bytes : available_memory_bytes();
  if (bytes > limit)
    throw InputError(path.string(), "voxel data needs " + human_bytes(bytes) + " but only " +
                                        human_bytes(limit) + " of memory is available");
}

FileFormat detect_format(const fs::path& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) return FileFormat::dicom;
  const std::string n = name_of(path);
  if (ends_with(n, ".nrrd") || ends_with(n, ".nhdr")) return FileFormat::nrrd;
  if (ends_with(n, ".mha") || ends_with(n, ".mhd")) return FileFormat::metaimage;
  if (ends_with(n, ".nii") || ends_with(n, ".nii.gz")) return FileFormat::nifti;
  if (ends_with(n, ".dcm") || ends_with(n, ".dicom") || ends_with(n, ".ima") ||
      detail::looks_like_dicom(path))
    return FileFormat::dicom;
  // No known extension: look at the first bytes.
  std::ifstream in(path, std::ios::binary);
  char head[352] = {};
  in.read(head, sizeof head);
  const auto got = static_cast<std::size_t>(in.gcount());
  if (got >= 4 && std::memcmp(head, "NRRD", 4) == 0) return FileFormat::nrrd;
  const std::string text(head, got);
  if (text.find("ObjectType") != std::string::npos || text.find("NDims") != std::string::npos)
    return FileFormat::metaimage;
  if (got >= 348 && std::memcmp(head + 344, "n+1", 4) == 0) return FileFormat::nifti;
  // Raw voxels need their header: name it where one lies beside them with the same stem.
  for (const char* ext : {".nhdr", ".mhd"}) {
    fs::path header = path;
    header.replace_extension(ext);
    if (fs::exists(header, ec))
      throw InputError(path.string(), "unknown file format: raw voxels need their header; open " +
                                          header.string() + " beside it");
  }
  throw InputError(path.string(),
                   "unknown file format (expected .nrrd, .nhdr, .mha, .mhd, .nii, .nii.gz, DICOM)");
}

Volume read_volume(const fs::path& path, const ReadOptions& opt) {
  std::error_code ec;
  const auto st = fs::status(path, ec);
  if (ec || !fs::exists(st)) throw InputError(path.string(), "no such file");
  if (fs::is_directory(st)) return detail::read_dicom(path, opt);  // a DICOM series' folder
  if (!fs::is_regular_file(st)) throw InputError(path.string(), "is not a regular file");
  if (fs::file_size(path, ec) == 0) throw InputError(path.string(), "file is empty");
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw InputError(path.string(), "cannot open for reading (permission denied?)");
  }
  switch (detect_format(path)) {
    case FileFormat::nrrd:
      return detail::read_nrrd(path, opt);
    case FileFormat::metaimage:
      return detail::read_metaimage(path, opt);
    case FileFormat::nifti:
      return detail::read_nifti(path, opt);
    case FileFormat::dicom:
      return detail::read_dicom(path, opt);
  }
  throw InputError(path.string(), "unknown file format");
}

void write_volume(const fs::path& path, const Volume& v, const WriteOptions& opt) {
  const std::string n = name_of(path);
  const bool nrrd = ends_with(n, ".nrrd") || ends_with(n, ".nhdr");
  const bool meta = ends_with(n, ".mha") || ends_with(n, ".mhd");
  const bool nifti = ends_with(n, ".nii") || ends_with(n, ".nii.gz");
  if (!nrrd && !meta && !nifti)
    throw InputError(path.string(),
                     "cannot write this format (use .nrrd, .nhdr, .mha, .mhd, .nii or .nii.gz)");
  write_atomically(path, [&](const fs::path& tmp) {
    if (nrrd)
      detail::write_nrrd(path, tmp, v, opt);
    else if (meta)
      detail::write_metaimage(path, tmp, v, opt);
    else
      detail::write_nifti(path, tmp, v, opt);
  });
}

namespace detail {

bool host_is_big_endian() {
  const std::uint16_t x = 1;
  unsigned char c;
  std::memcpy(&c, &x, 1);
  return c == 0;
}

void swap_bytes(void* data, std::size_t n, std::size_t width) {
  auto* p = static_cast<unsigned char*>(data);
  if (width < 2) return;
  for (std::size_t i = 0; i < n; ++i, p += width) std::reverse(p, p + width);
}

}  // namespace detail

}  // namespace strata
