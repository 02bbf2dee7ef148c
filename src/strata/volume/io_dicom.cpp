// DICOM: a series of single-frame slices (a folder, or one file of the series) or one multi-frame
// file, through GDCM (parsing, and decoding every transfer syntax GDCM knows, JPEG and JPEG 2000
// included).  Which files make the volume and on which grid is dicom_series.h's part; this file
// scans the headers, decodes the pixels, and runs both in a child process (read_dicom, below).
// DICOM's patient coordinates are LPS, Strata's world, so no axis is flipped.  GDCM's own
// diagnostics are silenced: they are multi-line reports on stderr.
#include <fcntl.h>
#include <gdcmDataSet.h>
#include <gdcmExplicitDataElement.h>
#include <gdcmFileMetaInformation.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmImplicitDataElement.h>
#include <gdcmPixelFormat.h>
#include <gdcmScanner.h>
#include <gdcmTag.h>
#include <gdcmTrace.h>
#include <gdcmTransferSyntax.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <functional>
#include <mutex>
#include <optional>
#include <set>
#include <vector>

#include "strata/util/error.h"
#include "strata/volume/dicom_series.h"
#include "strata/volume/io.h"

namespace strata::detail {

namespace fs = std::filesystem;

namespace {

void silence_gdcm() {
  static std::once_flag once;
  std::call_once(once, [] {
    gdcm::Trace::SetDebug(false);
    gdcm::Trace::SetWarning(false);
    gdcm::Trace::SetError(false);
  });
}

/// Where the child process is (read_dicom): the file GDCM parses next and why ('F' its header
/// while looking for the series, 'P' its pixels as a slice of it), so that an abort inside GDCM
/// can be blamed on it.
using Parsing = std::function<void(const std::string& file, char phase)>;

/// The header values of every file that parses as DICOM, one file at a time (so that Parsing
/// knows which file GDCM is in).
dicom::Headers scan_headers(const std::vector<std::string>& files, const Parsing& parsing) {
  dicom::Headers h;
  for (const std::string& f : files) {
    parsing(f, 'F');
    gdcm::Scanner sc;
    for (const std::uint32_t t : dicom::scanned_tags())
      sc.AddTag(gdcm::Tag(static_cast<std::uint16_t>(t >> 16), static_cast<std::uint16_t>(t)));
    if (!sc.Scan({f}) || !sc.IsKey(f.c_str())) continue;
    auto& values = h.files[f];
    for (const std::uint32_t t : dicom::scanned_tags())
      if (const char* v = sc.GetValue(f.c_str(), gdcm::Tag(static_cast<std::uint16_t>(t >> 16),
                                                           static_cast<std::uint16_t>(t))))
        values[t] = v;
  }
  return h;
}

std::vector<std::string> files_in(const fs::path& dir, bool recursive) {
  std::vector<std::string> out;
  std::error_code ec;
  auto add = [&](const fs::directory_entry& e) {
    std::error_code fe;
    if (e.is_regular_file(fe) && e.path().filename().string().front() != '.')
      out.push_back(e.path().string());
  };
  if (recursive) {
    for (fs::recursive_directory_iterator
             it(dir, fs::directory_options::skip_permission_denied, ec),
         end;
         !ec && it != end; it.increment(ec))
      add(*it);
  } else {
    for (fs::directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec), end;
         !ec && it != end; it.increment(ec))
      add(*it);
  }
  if (ec) throw InputError(dir.string(), "cannot list the folder (" + ec.message() + ")");
  std::sort(out.begin(), out.end());  // deterministic whatever the file system's order
  return out;
}

gdcm::Image read_image(const std::string& file, const Parsing& parsing) {
  parsing(file, 'P');
  gdcm::ImageReader r;
  r.SetFileName(file.c_str());
  if (!r.Read()) throw InputError(file, "cannot read as a DICOM image (corrupt or truncated?)");
  // GDCM reads a file cut short inside its last element (the pixel data) without complaint, the
  // missing bytes zero: compare the file with the length of what was parsed.
  const gdcm::File& f = r.GetFile();
  const gdcm::TransferSyntax ts = f.GetHeader().GetDataSetTransferSyntax();
  const std::uint64_t parsed =
      std::uint64_t(f.GetHeader().GetFullLength()) +
      std::uint64_t(ts.IsExplicit() ? f.GetDataSet().GetLength<gdcm::ExplicitDataElement>()
                                    : f.GetDataSet().GetLength<gdcm::ImplicitDataElement>());
  std::error_code ec;
  const std::uint64_t size = fs::file_size(file, ec);
  if (!ec && size < parsed)
    throw InputError(
        file, "is truncated: " + std::to_string(size) + " of " + std::to_string(parsed) + " bytes");
  return r.GetImage();
}

/// Decodes `im` (count pixels, all its frames) into v's voxels from `offset`: BitsStored bits,
/// sign-extended where PixelRepresentation says signed (the bits above are not part of the
/// pixel: old files keep overlays there), times the slope plus the intercept.
void decode(const std::string& file, const gdcm::Image& im, std::size_t count, int bits_stored,
            bool is_signed, double slope, double intercept, Volume& v, std::size_t offset) {
  const gdcm::PixelFormat& pf = im.GetPixelFormat();
  if (pf.GetSamplesPerPixel() != 1)
    throw InputError(file, "has " + std::to_string(pf.GetSamplesPerPixel()) +
                               " samples per pixel (colour); Strata reads grayscale scans");
  const unsigned alloc = pf.GetBitsAllocated();
  if (alloc != 8 && alloc != 16 && alloc != 32)
    throw InputError(file, std::to_string(alloc) + " bits allocated per pixel is not supported");
  if (static_cast<int>(pf.GetBitsStored()) != bits_stored ||
      (pf.GetPixelRepresentation() == 1) != is_signed)
    throw InputError(file, "pixel format differs from the series' first slice");
  const std::size_t width = alloc / 8;
  if (im.GetBufferLength() < count * width)
    throw InputError(file, "pixel data holds " + std::to_string(im.GetBufferLength()) +
                               " bytes, the image needs " + std::to_string(count * width));
  std::vector<char> buf(im.GetBufferLength());
  if (!im.GetBuffer(buf.data()))
    throw InputError(
        file, "cannot decode the pixel data (transfer syntax " +
                  std::string(gdcm::TransferSyntax::GetTSString(im.GetTransferSyntax())) + ")");
  const unsigned bits = static_cast<unsigned>(bits_stored);
  const std::uint64_t mask = (1ull << bits) - 1;
  std::visit(
      [&](auto& g) {
        using T = typename std::decay_t<decltype(g)>::value_type;
        for (std::size_t i = 0; i < count; ++i) {
          std::uint64_t raw = 0;
          if (width == 1) {
            raw = static_cast<unsigned char>(buf[i]);
          } else if (width == 2) {
            std::uint16_t x;
            std::memcpy(&x, buf.data() + 2 * i, 2);
            raw = x;
          } else {
            std::uint32_t x;
            std::memcpy(&x, buf.data() + 4 * i, 4);
            raw = x;
          }
          raw &= mask;
          std::int64_t s = static_cast<std::int64_t>(raw);
          if (is_signed && (raw >> (bits - 1)) & 1u) s -= static_cast<std::int64_t>(1ull << bits);
          g.data[offset + i] = static_cast<T>(static_cast<double>(s) * slope + intercept);
        }
      },
      v.grid);
}

/// A 32-bit integer volume whose values fit 16 bits, in 16 bits: signed 16-bit CT with intercept
/// -1024 could in principle reach below -32768, so the header alone asks for 32 bits, but real
/// scans never do, and everything after reading is cheaper at half the size.
Volume narrowed(Volume v) {
  const auto* g = std::get_if<Grid<std::int32_t>>(&v.grid);
  if (!g || g->data.empty()) return v;
  const auto [lo, hi] = std::minmax_element(g->data.begin(), g->data.end());
  if (*lo < -32768 || *hi > 65535 || (*lo < 0 && *hi > 32767)) return v;
  Volume out = make_volume(*lo < 0 ? VoxelType::i16 : VoxelType::u16, g->geom);
  std::visit(
      [&](auto& dst) {
        using T = typename std::decay_t<decltype(dst)>::value_type;
        for (std::size_t n = 0; n < dst.data.size(); ++n) dst.data[n] = static_cast<T>(g->data[n]);
      },
      out.grid);
  return out;
}

/// One multi-frame file (enhanced CT/MR, or any file with NumberOfFrames > 1): GDCM gives the
/// frames' common geometry.
Volume read_multiframe(const std::string& file, const ReadOptions& opt, const Parsing& parsing) {
  const gdcm::Image im = read_image(file, parsing);
  if (im.GetNumberOfDimensions() != 3)
    throw InputError(file, "multi-frame file without a 3D geometry");
  Geometry g;
  for (unsigned a = 0; a < 3; ++a) g.dims[a] = im.GetDimension(a);
  const gdcm::PixelFormat& pf = im.GetPixelFormat();
  const int bits = static_cast<int>(pf.GetBitsStored());
  const bool is_signed = pf.GetPixelRepresentation() == 1;
  if (bits < 1 || bits > 32)
    throw InputError(file, "bits stored " + std::to_string(bits) + " is not supported");
  const VoxelType t =
      dicom::output_type(file, bits, is_signed, {im.GetSlope()}, {im.GetIntercept()});
  const std::size_t count = checked_voxel_count(g.dims, 1, file);
  check_fits_in_memory(file, count * (pf.GetBitsAllocated() / 8 + bytes_of(t)), opt);
  const double* dc = im.GetDirectionCosines();
  const double row[3] = {dc[0], dc[1], dc[2]}, col[3] = {dc[3], dc[4], dc[5]};
  double n[3] = {row[1] * col[2] - row[2] * col[1], row[2] * col[0] - row[0] * col[2],
                 row[0] * col[1] - row[1] * col[0]};
  const double nn = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (!(nn > 0.5)) throw InputError(file, "image orientation is degenerate");
  for (unsigned a = 0; a < 3; ++a) {
    g.spacing[a] = im.GetSpacing(a);
    if (!(g.spacing[a] > 0) || !std::isfinite(g.spacing[a])) g.spacing[a] = 1;
    g.origin[a] = im.GetOrigin(a);
    g.direction[3 * a + 0] = row[a];
    g.direction[3 * a + 1] = col[a];
    g.direction[3 * a + 2] = n[a] / nn;
  }
  Volume v = make_volume(t, g);
  decode(file, im, count, bits, is_signed, im.GetSlope(), im.GetIntercept(), v, 0);
  return narrowed(std::move(v));
}

/// The reading itself, in the child process of read_dicom.
/// `skip`: files not to look at (GDCM died parsing them in an earlier attempt).
Volume read_dicom_here(const fs::path& path, const ReadOptions& opt, const Parsing& parsing,
                       const std::set<std::string>& skip) {
  silence_gdcm();
  std::error_code ec;
  const bool folder = fs::is_directory(path, ec);
  const fs::path dir = folder ? path : (path.has_parent_path() ? path.parent_path() : ".");
  // A folder is searched with its subfolders (exports nest series in folders); a file stands
  // for its own series, looked for beside it.
  std::vector<std::string> files = files_in(dir, folder);
  std::erase_if(files, [&](const std::string& f) { return skip.count(f) > 0; });
  const dicom::Headers headers = scan_headers(files, parsing);
  const std::string self = (dir / path.filename()).string();  // as files_in spells it
  const dicom::SeriesPlan plan = dicom::plan_series(path, folder, self, files.size(), headers);
  if (!plan.multiframe.empty()) return read_multiframe(plan.multiframe, opt, parsing);

  const Geometry& g = plan.geom;
  const std::size_t per_slice = static_cast<std::size_t>(g.dims[0] * g.dims[1]);
  check_fits_in_memory(plan.subject,
                       checked_voxel_count(g.dims, bytes_of(plan.type), plan.subject) +
                           per_slice * static_cast<std::size_t>(plan.bits_allocated / 8),
                       opt);
  Volume v = make_volume(plan.type, g);
  for (std::size_t k = 0; k < plan.slices.size(); ++k) {
    const gdcm::Image im = read_image(plan.slices[k], parsing);
    if (im.GetDimension(0) != g.dims[0] || im.GetDimension(1) != g.dims[1])
      throw InputError(plan.slices[k], "pixel data does not match the header's rows and columns");
    decode(plan.slices[k], im, per_slice, plan.bits_stored, plan.is_signed, plan.slopes[k],
           plan.intercepts[k], v, k * per_slice);
  }
  return narrowed(std::move(v));
}

// The child's messages to the parent: a type byte, a 64-bit length, the payload.  'F' the file
// GDCM is about to parse, 'E' an InputError (subject, NUL, reason), 'V' the volume (its
// geometry and type, then the voxels' bytes).
struct VolumeHead {
  std::int64_t dims[3];
  double spacing[3], origin[3], direction[9];
  std::int32_t type;
};

bool write_all(int fd, const void* data, std::size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<std::size_t>(w);
  }
  return true;
}

bool read_all(int fd, void* data, std::size_t n) {
  char* p = static_cast<char*>(data);
  while (n > 0) {
    const ssize_t r = ::read(fd, p, n);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) return false;
    p += r;
    n -= static_cast<std::size_t>(r);
  }
  return true;
}

bool send(int fd, char type, const void* data, std::size_t n, const void* more = nullptr,
          std::size_t more_n = 0) {
  const std::uint64_t len = n + more_n;
  return write_all(fd, &type, 1) && write_all(fd, &len, sizeof len) && write_all(fd, data, n) &&
         (more_n == 0 || write_all(fd, more, more_n));
}

[[noreturn]] void child(int fd, const fs::path& path, const ReadOptions& opt,
                        const std::set<std::string>& skip) {
  try {
    const Volume v = read_dicom_here(
        path, opt,
        [fd](const std::string& f, char phase) {
          if (!send(fd, phase, f.data(), f.size())) ::_exit(3);
        },
        skip);
    const Geometry& g = v.geom();
    VolumeHead h{};
    for (int a = 0; a < 3; ++a) {
      h.dims[a] = g.dims[a];
      h.spacing[a] = g.spacing[a];
      h.origin[a] = g.origin[a];
    }
    for (int e = 0; e < 9; ++e) h.direction[e] = g.direction[e];
    h.type = static_cast<std::int32_t>(v.type());
    const void* bytes =
        std::visit([](const auto& grid) -> const void* { return grid.data.data(); }, v.grid);
    send(fd, 'V', &h, sizeof h, bytes, v.size() * bytes_of(v.type()));
  } catch (const InputError& e) {
    const std::string m = e.subject() + std::string(1, '\0') + e.reason();
    send(fd, 'E', m.data(), m.size());
  } catch (const std::exception& e) {
    const std::string m = path.string() + std::string(1, '\0') + "cannot read: " + e.what();
    send(fd, 'E', m.data(), m.size());
  }
  ::_exit(0);  // no atexit handlers, no stdio flush: the parent owns those
}

std::string describe_exit(int status) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = sig == SIGABRT   ? "SIGABRT"
                       : sig == SIGSEGV ? "SIGSEGV"
                       : sig == SIGKILL ? "SIGKILL (out of memory?)"
                                        : nullptr;
    return "signal " + std::to_string(sig) + (name ? std::string(" ") + name : std::string());
  }
  return "exit code " + std::to_string(WEXITSTATUS(status));
}

/// What one child process came back with.
struct Attempt {
  std::optional<Volume> volume;
  bool error = false;  // an InputError: subject, reason
  std::string subject, reason;
  std::string parsing;  // the last file it started parsing, and how ('F' or 'P')
  char phase = 0;
  int status = 0;  // from waitpid
};

Attempt attempt(const fs::path& path, const ReadOptions& opt, const std::set<std::string>& skip) {
  int fds[2];
  if (::pipe(fds) != 0)
    throw std::runtime_error("cannot create a pipe: " + std::string(std::strerror(errno)));
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::runtime_error("cannot fork: " + std::string(std::strerror(errno)));
  }
  if (pid == 0) {
    ::close(fds[0]);
    // GDCM's failed assertions print multi-line reports: the parent's one line says it.
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) ::dup2(null, 2);
    child(fds[1], path, opt, skip);
  }
  ::close(fds[1]);
  Attempt r;
  for (;;) {
    char type = 0;
    std::uint64_t len = 0;
    if (!read_all(fds[0], &type, 1) || !read_all(fds[0], &len, sizeof len)) break;
    if (type == 'V' && len >= sizeof(VolumeHead)) {
      VolumeHead h{};
      if (!read_all(fds[0], &h, sizeof h)) break;
      Geometry g;
      for (int a = 0; a < 3; ++a) {
        g.dims[a] = h.dims[a];
        g.spacing[a] = h.spacing[a];
        g.origin[a] = h.origin[a];
      }
      for (int e = 0; e < 9; ++e) g.direction[e] = h.direction[e];
      Volume v = make_volume(static_cast<VoxelType>(h.type), g);
      void* bytes = std::visit([](auto& grid) -> void* { return grid.data.data(); }, v.grid);
      if (len - sizeof h != v.size() * bytes_of(v.type()) ||
          !read_all(fds[0], bytes, v.size() * bytes_of(v.type())))
        break;
      r.volume = std::move(v);
    } else {
      std::string m(len, '\0');
      if (!read_all(fds[0], m.data(), m.size())) break;
      if (type == 'F' || type == 'P') {
        r.parsing = m;
        r.phase = type;
      } else if (type == 'E') {
        const std::size_t nul = m.find('\0');
        r.subject = m.substr(0, nul);
        r.reason = nul == std::string::npos ? std::string() : m.substr(nul + 1);
        r.error = true;
      }
    }
  }
  ::close(fds[0]);
  while (::waitpid(pid, &r.status, 0) < 0 && errno == EINTR) {
  }
  return r;
}

}  // namespace

// GDCM as Debian builds it keeps its assertions, and a malformed file can trip one (found by
// fuzzing: an abort inside its data element parser), which would take the whole program down.
// So the reading runs in a child process that sends the volume back through a pipe.  If GDCM
// dies on a file while the child looks for the series (a stray broken file beside the slices),
// the reading starts again without that file; if it dies on the file the user named or on a
// slice of the series, the error names that file.  The volume briefly exists twice (the child's
// copy and the parent's).
Volume read_dicom(const fs::path& path, const ReadOptions& opt) {
  std::error_code ec;
  const bool folder = fs::is_directory(path, ec);
  const fs::path dir = folder ? path : (path.has_parent_path() ? path.parent_path() : ".");
  const std::string self = (dir / path.filename()).string();
  std::set<std::string> skipped;
  for (;;) {
    Attempt r = attempt(path, opt, skipped);
    if (r.volume) return std::move(*r.volume);
    std::string also;
    if (!skipped.empty())
      also = " (" + std::to_string(skipped.size()) + " file" + (skipped.size() > 1 ? "s" : "") +
             " skipped that GDCM could not parse, the first " + *skipped.begin() + ")";
    if (r.error) throw InputError(r.subject, r.reason + also);
    const bool stray = r.phase == 'F' && (folder || r.parsing != self);
    if (!stray || skipped.size() >= 16)
      throw InputError(r.parsing.empty() ? path.string() : r.parsing,
                       "malformed DICOM data: GDCM stopped while parsing it (" +
                           describe_exit(r.status) + ")" + also);
    skipped.insert(r.parsing);
  }
}

bool looks_like_dicom(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  char head[132] = {};
  in.read(head, sizeof head);
  return in.gcount() == 132 && std::memcmp(head + 128, "DICM", 4) == 0;
}

}  // namespace strata::detail
