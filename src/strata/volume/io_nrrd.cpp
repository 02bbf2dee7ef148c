// NRRD through teem (https://teem.sourceforge.net/nrrd/): teem is the reference implementation of
// the format, so detached headers, slice patterns ("data file: name.%d 1 93 1"), LIST, every
// encoding and both endiannesses behave exactly as the spec says.  Strata adds what teem leaves to
// the caller: a size check before allocating, a check that raw data files are exactly as long as
// the header says, and one-line error messages.
#include <teem/nrrd.h>

#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "strata/util/error.h"
#include "strata/volume/io.h"

namespace strata::detail {

namespace fs = std::filesystem;

namespace {

/// The most specific line of teem's biff error stack, without the "[nrrd] function:" prefix.
std::string teem_error() {
  char* err = biffGetDone(NRRD);
  std::string all = err ? err : "unknown teem error";
  free(err);
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start < all.size()) {
    std::size_t end = all.find('\n', start);
    if (end == std::string::npos) end = all.size();
    std::string line = all.substr(start, end - start);
    if (!line.empty()) lines.push_back(line);
    start = end + 1;
  }
  if (lines.empty()) return "unknown teem error";
  // The deepest message is the last line; skip generic "trouble" lines.
  std::string best = lines.back();
  for (auto it = lines.rbegin(); it != lines.rend(); ++it)
    if (it->find("trouble") == std::string::npos) {
      best = *it;
      break;
    }
  const auto colon = best.find(": ");
  if (best.rfind("[", 0) == 0 && colon != std::string::npos) best = best.substr(colon + 2);
  return best;
}

struct NrrdDeleter {
  void operator()(Nrrd* n) const { nrrdNuke(n); }
};
struct NioDeleter {
  void operator()(NrrdIoState* n) const { nrrdIoStateNix(n); }
};
using NrrdPtr = std::unique_ptr<Nrrd, NrrdDeleter>;
using NioPtr = std::unique_ptr<NrrdIoState, NioDeleter>;

VoxelType voxel_type_from_teem(int t, const fs::path& path) {
  switch (t) {
    case nrrdTypeUChar:
      return VoxelType::u8;
    case nrrdTypeChar:
      return VoxelType::i8;
    case nrrdTypeUShort:
      return VoxelType::u16;
    case nrrdTypeShort:
      return VoxelType::i16;
    case nrrdTypeUInt:
      return VoxelType::u32;
    case nrrdTypeInt:
      return VoxelType::i32;
    case nrrdTypeFloat:
      return VoxelType::f32;
    case nrrdTypeDouble:
      return VoxelType::f64;
    default:
      throw InputError(path.string(),
                       std::string("voxel type \"") + airEnumStr(nrrdType, t) +
                           "\" is not supported (8/16/32-bit integers, float, double)");
  }
}

int teem_type(VoxelType t) {
  switch (t) {
    case VoxelType::u8:
      return nrrdTypeUChar;
    case VoxelType::i8:
      return nrrdTypeChar;
    case VoxelType::u16:
      return nrrdTypeUShort;
    case VoxelType::i16:
      return nrrdTypeShort;
    case VoxelType::u32:
      return nrrdTypeUInt;
    case VoxelType::i32:
      return nrrdTypeInt;
    case VoxelType::f32:
      return nrrdTypeFloat;
    case VoxelType::f64:
      return nrrdTypeDouble;
  }
  return nrrdTypeUnknown;
}

/// Geometry from the header: sizes, then space directions + origin if present, else spacings.
Geometry geometry_of(const Nrrd* n, const fs::path& path) {
  if (n->dim != 3 && n->dim != 2)
    throw InputError(path.string(), "has dimension " + std::to_string(n->dim) +
                                        "; Strata reads scalar 2D or 3D volumes");
  Geometry g;
  for (unsigned a = 0; a < 3; ++a)
    g.dims[a] = a < n->dim ? static_cast<std::int64_t>(n->axis[a].size) : 1;
  // A "space" with no "space directions" (VTK's headsq header: "space: 3D-left-handed" beside
  // "spacings") places nothing: its spacings are the geometry.
  bool directions = false;
  for (unsigned a = 0; a < n->dim; ++a)
    directions = directions || std::isfinite(n->axis[a].spaceDirection[0]);
  if (n->spaceDim > 0 && directions) {
    if (n->spaceDim != 3)
      throw InputError(path.string(), "space dimension " + std::to_string(n->spaceDim) +
                                          " is not supported (need a 3D space)");
    // Anatomical spaces are turned into LPS, the convention of DICOM and ITK: RAS negates x
    // and y, LAS (Analyze's) y.  "3D-right-handed" and the like place the grid but name no
    // patient axes.
    const bool ras = n->space == nrrdSpaceRightAnteriorSuperior ||
                     n->space == nrrdSpaceRightAnteriorSuperiorTime;
    const bool las =
        n->space == nrrdSpaceLeftAnteriorSuperior || n->space == nrrdSpaceLeftAnteriorSuperiorTime;
    const double flip[3] = {ras ? -1.0 : 1.0, ras || las ? -1.0 : 1.0, 1.0};
    // (scanner-xyz is the scanner's own frame, ACR-NEMA's, not the patient's.)
    g.anatomical = ras || las || n->space == nrrdSpaceLeftPosteriorSuperior ||
                   n->space == nrrdSpaceLeftPosteriorSuperiorTime;
    for (unsigned a = 0; a < n->dim; ++a) {
      const double* d = n->axis[a].spaceDirection;
      const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (!(len > 0) || !std::isfinite(len))
        throw InputError(path.string(), "space direction of axis " + std::to_string(a) +
                                            " is zero or not a number");
      g.spacing[a] = len;
      for (int r = 0; r < 3; ++r) g.direction[3 * r + a] = flip[r] * d[r] / len;
    }
    for (int r = 0; r < 3; ++r)
      g.origin[r] = std::isfinite(n->spaceOrigin[r]) ? flip[r] * n->spaceOrigin[r] : 0.0;
  } else {
    for (unsigned a = 0; a < n->dim; ++a) {
      const double s = n->axis[a].spacing;
      g.spacing[a] = std::isfinite(s) && s != 0 ? std::abs(s) : 1.0;
    }
    // A space's origin still places the grid (no directions: the axes are the space's).
    if (n->spaceDim == 3)
      for (int r = 0; r < 3; ++r)
        if (std::isfinite(n->spaceOrigin[r])) g.origin[r] = n->spaceOrigin[r];
  }
  return g;
}

/// The data file names of a detached header, resolved against the header's folder.
std::vector<fs::path> data_files(const NrrdIoState* nio, const fs::path& header) {
  std::vector<fs::path> out;
  const fs::path dir = header.has_parent_path() ? header.parent_path() : fs::path(".");
  auto resolve = [&](const std::string& name) {
    fs::path p(name);
    return p.is_absolute() ? p : dir / p;
  };
  if (nio->dataFNFormat) {
    const int step = nio->dataFNStep;
    if (step == 0) return out;
    char buf[4096];
    for (int i = nio->dataFNMin; step > 0 ? i <= nio->dataFNMax : i >= nio->dataFNMax; i += step) {
      std::snprintf(buf, sizeof buf, nio->dataFNFormat, i);
      out.push_back(resolve(buf));
    }
  } else if (nio->dataFNArr) {
    for (unsigned i = 0; i < nio->dataFNArr->len; ++i) out.push_back(resolve(nio->dataFN[i]));
  }
  return out;
}

/// For raw data without skips, the data must be exactly as long as the header says: a shorter
/// file is truncated, a longer one means the sizes in the header are wrong.
void check_raw_length(const NrrdIoState* nio, const fs::path& path, std::size_t bytes) {
  if (nio->encoding != nrrdEncodingRaw || nio->lineSkip != 0 || nio->byteSkip != 0 ||
      nio->dataFSkip)
    return;
  std::error_code ec;
  const auto files = data_files(nio, path);
  if (files.empty()) {
    // Attached: the data follows the blank line that ends the header.
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) return;
    std::string head(65536, '\0');
    const std::size_t got = std::fread(head.data(), 1, head.size(), f);
    std::fclose(f);
    head.resize(got);
    std::size_t end = head.find("\n\n");
    std::size_t skip = 2;
    if (const auto crlf = head.find("\r\n\r\n"); crlf != std::string::npos && crlf < end) {
      end = crlf;
      skip = 4;
    }
    if (end == std::string::npos) return;
    const std::size_t have = fs::file_size(path, ec) - (end + skip);
    if (!ec && have > bytes)
      throw InputError(path.string(), "has " + std::to_string(have) +
                                          " bytes of raw data but its " + "header sizes need " +
                                          std::to_string(bytes));
    return;
  }
  if (bytes % files.size() != 0) return;
  const std::size_t per_file = bytes / files.size();
  for (const auto& f : files) {
    const auto have = fs::file_size(f, ec);
    if (ec) throw InputError(f.string(), "missing data file named by header " + path.string());
    if (have != per_file)
      throw InputError(path.string(),
                       "data file " + f.filename().string() + " has " + std::to_string(have) +
                           " bytes but the header sizes need " + std::to_string(per_file) +
                           (have < per_file ? " (truncated)" : ""));
  }
}

}  // namespace

Volume read_nrrd(const fs::path& path, const ReadOptions& opt) {
  // Only NRRD itself: teem would otherwise try its other formats (PNM, plain text tables) on a
  // file that merely has a .nrrd name.
  {
    char magic[9] = {};
    std::FILE* f = std::fopen(path.c_str(), "rb");
    const std::size_t got = f ? std::fread(magic, 1, sizeof magic, f) : 0;
    if (f) std::fclose(f);
    if (got < 9 || std::memcmp(magic, "NRRD000", 7) != 0 || magic[7] < '1' || magic[7] > '9' ||
        (magic[8] != '\n' && magic[8] != '\r'))
      throw InputError(path.string(), "not a NRRD file (it does not start with NRRD000x)");
  }
  // Pass 1: the header only, so that sizes are checked before anything is allocated.
  NrrdPtr header(nrrdNew());
  NioPtr nio(nrrdIoStateNew());
  nio->skipData = AIR_TRUE;
  if (nrrdLoad(header.get(), path.c_str(), nio.get()))
    throw InputError(path.string(), teem_error());
  const Geometry g = geometry_of(header.get(), path);
  const VoxelType type = voxel_type_from_teem(header->type, path);
  const std::size_t bytes =
      checked_voxel_count(g.dims, bytes_of(type), path.string()) * bytes_of(type);
  check_fits_in_memory(path, bytes, opt);
  for (const auto& f : data_files(nio.get(), path)) {
    std::error_code ec;
    if (fs::exists(f, ec) && !fs::is_regular_file(f, ec))
      throw InputError(path.string(), "data file " + f.string() + " is not a regular file");
  }
  check_raw_length(nio.get(), path, bytes);

  // Pass 2: the data.
  NrrdPtr full(nrrdNew());
  if (nrrdLoad(full.get(), path.c_str(), nullptr)) {
    const std::string why = teem_error();
    if (nio->encoding == nrrdEncodingGzip || nio->encoding == nrrdEncodingBzip2)
      throw InputError(path.string(), std::string(nio->encoding->name) +
                                          " data is corrupt or truncated (" + why + ")");
    if (nio->encoding == nrrdEncodingRaw)
      throw InputError(path.string(), "raw data is truncated (" + why + ")");
    throw InputError(path.string(), why);
  }
  if (!full->data) throw InputError(path.string(), "no voxel data was read");
  Volume v = make_volume(type, g);
  std::visit(
      [&](auto& grid) {
        std::memcpy(grid.data.data(), full->data, grid.data.size() * sizeof(grid.data[0]));
      },
      v.grid);
  return v;
}

void write_nrrd(const fs::path& final_path, const fs::path& tmp, const Volume& v,
                const WriteOptions& opt) {
  const Geometry& g = v.geom();
  NrrdPtr n(nrrdNew());
  size_t sizes[3] = {static_cast<size_t>(g.dims[0]), static_cast<size_t>(g.dims[1]),
                     static_cast<size_t>(g.dims[2])};
  void* data = std::visit(
      [](const auto& grid) {
        return const_cast<void*>(static_cast<const void*>(grid.data.data()));
      },
      v.grid);
  if (nrrdWrap_nva(n.get(), data, teem_type(v.type()), 3, sizes))
    throw InputError(final_path.string(), teem_error());
  // A grid that names no patient axes stays so when it is read again (strata info, the
  // starter scene's camera).
  n->space = g.anatomical ? nrrdSpaceLeftPosteriorSuperior : nrrdSpace3DRightHanded;
  n->spaceDim = 3;
  for (int a = 0; a < 3; ++a) {
    for (int r = 0; r < 3; ++r)
      n->axis[a].spaceDirection[r] = g.direction[3 * r + a] * g.spacing[a];
    n->axis[a].kind = nrrdKindDomain;
    n->spaceOrigin[a] = g.origin[a];
  }
  NioPtr nio(nrrdIoStateNew());
  nio->encoding = opt.compress ? nrrdEncodingGzip : nrrdEncodingRaw;
  nio->zlibLevel = 6;
  const bool detached = final_path.extension() == ".nhdr";
  std::error_code ec;
  if (!detached) {
    const int rc = nrrdSave(tmp.c_str(), n.get(), nio.get());
    n->data = nullptr;  // owned by the Volume
    if (rc) throw InputError(final_path.string(), teem_error());
    return;
  }
  // Detached: teem names the data file after the header, so write both under their final names
  // in a private folder, move the data file into place, and leave the header at `tmp`.
  const fs::path dir = tmp.parent_path() / (tmp.filename().string() + ".d");
  fs::create_directories(dir);
  nio->detachedHeader = AIR_TRUE;
  const int rc = nrrdSave((dir / final_path.filename()).c_str(), n.get(), nio.get());
  n->data = nullptr;
  if (rc) {
    fs::remove_all(dir, ec);
    throw InputError(final_path.string(), teem_error());
  }
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.path().filename() == final_path.filename())
      fs::rename(e.path(), tmp);
    else
      fs::rename(e.path(), final_path.parent_path().empty()
                               ? e.path().filename()
                               : final_path.parent_path() / e.path().filename());
  }
  fs::remove_all(dir, ec);
}

}  // namespace strata::detail
