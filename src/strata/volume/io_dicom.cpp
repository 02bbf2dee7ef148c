// DICOM: a series of single-frame slices (a folder, or one file of the series) or one multi-frame
// file, through GDCM (parsing, and decoding every transfer syntax GDCM knows, JPEG and JPEG 2000
// included).  Which files make the volume and on which grid is dicom_series.h's part; this file
// scans the headers, decodes the pixels, and runs both in a child process (read_dicom, below).
// DICOM's patient coordinates are LPS, Strata's world, so no axis is flipped.  GDCM's own
// diagnostics are silenced: they are multi-line reports on stderr.
#include <fcntl.h>
#include <gdcmAttribute.h>
#include <gdcmDataSet.h>
#include <gdcmExplicitDataElement.h>
#include <gdcmFileMetaInformation.h>
#include <gdcmImage.h>
#include <gdcmImageReader.h>
#include <gdcmImplicitDataElement.h>
#include <gdcmPixelFormat.h>
#include <gdcmScanner.h>
#include <gdcmSequenceOfItems.h>
#include <gdcmStringFilter.h>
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

/// The ImagePositionPatient of every frame of a multi-frame file (per-frame functional groups,
/// plane position), or fewer when some frame has none.
std::vector<Vec3> frame_positions(const gdcm::DataSet& ds) {
  std::vector<Vec3> out;
  const gdcm::Tag per_frame(0x5200, 0x9230), plane(0x0020, 0x9113), ipp(0x0020, 0x0032);
  if (!ds.FindDataElement(per_frame)) return out;
  const gdcm::SmartPointer<gdcm::SequenceOfItems> frames =
      ds.GetDataElement(per_frame).GetValueAsSQ();
  if (!frames) return out;
  for (gdcm::SequenceOfItems::SizeType i = 1; i <= frames->GetNumberOfItems(); ++i) {
    const gdcm::DataSet& item = frames->GetItem(i).GetNestedDataSet();
    if (!item.FindDataElement(plane)) return out;
    const gdcm::SmartPointer<gdcm::SequenceOfItems> pp = item.GetDataElement(plane).GetValueAsSQ();
    if (!pp || pp->GetNumberOfItems() < 1) return out;
    const gdcm::DataSet& p = pp->GetItem(1).GetNestedDataSet();
    if (!p.FindDataElement(ipp) || p.GetDataElement(ipp).IsEmpty()) return out;
    gdcm::Attribute<0x0020, 0x0032> a;
    a.SetFromDataElement(p.GetDataElement(ipp));
    out.push_back({a.GetValue(0), a.GetValue(1), a.GetValue(2)});
  }
  return out;
}

/// `positions` and `padding`, when given, get a multi-frame file's frame positions and padding.
gdcm::Image read_image(const std::string& file, const Parsing& parsing,
                       std::vector<Vec3>* positions = nullptr, dicom::Padding* padding = nullptr) {
  parsing(file, 'P');
  gdcm::ImageReader r;
  r.SetFileName(file.c_str());
  if (!r.Read()) throw InputError(file, "cannot read as a DICOM image (corrupt or truncated?)");
  const gdcm::File& f = r.GetFile();
  if (positions) *positions = frame_positions(f.GetDataSet());
  if (padding) {
    gdcm::StringFilter sf;
    sf.SetFile(f);
    const auto value = [&](std::uint32_t t) {
      const gdcm::Tag tag(static_cast<std::uint16_t>(t >> 16), static_cast<std::uint16_t>(t));
      return f.GetDataSet().FindDataElement(tag) ? sf.ToString(tag) : std::string();
    };
    const std::string pv = value(dicom::kPaddingValue), pl = value(dicom::kPaddingLimit);
    const gdcm::PixelFormat& pf = r.GetImage().GetPixelFormat();
    *padding =
        dicom::padding_of(pv.empty() ? nullptr : pv.c_str(), pl.empty() ? nullptr : pl.c_str(),
                          pf.GetPixelRepresentation() == 1);
  }
  // GDCM reads a file cut short inside its last element (the pixel data) without complaint, the
  // missing bytes zero: compare the file with the length of what was parsed.  Only for files
  // with the preamble (GDCM counts its 132 bytes in any case) and not deflated (the parsed
  // length is the inflated one).
  const gdcm::TransferSyntax ts = f.GetHeader().GetDataSetTransferSyntax();
  if (f.GetHeader().GetPreamble().IsEmpty() ||
      ts == gdcm::TransferSyntax::DeflatedExplicitVRLittleEndian)
    return r.GetImage();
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
/// Pixels whose stored value is `padding`'s are flagged in `padded` (allocated on the first).
void decode(const std::string& file, const gdcm::Image& im, std::size_t count, int bits_stored,
            bool is_signed, double slope, double intercept, const dicom::Padding& padding,
            Volume& v, std::size_t offset, std::vector<std::uint8_t>& padded) {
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
          // A padding value outside BitsStored's range (-3024 in 12 bits) matches nothing: GDCM
          // hands over the stored bits only, and those bits alone would alias real values.
          if (padding.contains(s)) {
            if (padded.empty()) padded.assign(v.size(), 0);
            padded[offset + i] = 1;
          }
        }
      },
      v.grid);
}

/// The padded voxels (decode) set to the lowest value of the others: padding (-2000 or -3024 HU
/// outside a CT's reconstruction circle, 0 around an MR) is no part of the scan, and left as it
/// is it would stretch the value range that statistics, transfer functions and the renderer's
/// 16-bit quantization span. The lowest real value (air in a CT) looks the same in a picture.
void replace_padding(Volume& v, const std::vector<std::uint8_t>& padded) {
  if (padded.empty()) return;
  std::visit(
      [&](auto& g) {
        using T = typename std::decay_t<decltype(g)>::value_type;
        bool any = false;
        T lo{};
        for (std::size_t n = 0; n < g.data.size(); ++n)
          if (!padded[n] && (!any || g.data[n] < lo)) {
            lo = g.data[n];
            any = true;
          }
        if (!any) return;  // nothing but padding: kept as stored
        for (std::size_t n = 0; n < g.data.size(); ++n)
          if (padded[n]) g.data[n] = lo;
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
  std::vector<Vec3> positions;
  dicom::Padding padding;
  const gdcm::Image im = read_image(file, parsing, &positions, &padding);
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
  // The volume, GDCM's decoded buffer, the parent's copy (read_dicom), the padding's flags.
  check_fits_in_memory(
      file, count * (pf.GetBitsAllocated() / 8 + 2 * bytes_of(t) + (padding.on ? 1 : 0)), opt);
  const double* dc = im.GetDirectionCosines();
  const double row[3] = {dc[0], dc[1], dc[2]}, col[3] = {dc[3], dc[4], dc[5]};
  double n[3] = {row[1] * col[2] - row[2] * col[1], row[2] * col[0] - row[0] * col[2],
                 row[0] * col[1] - row[1] * col[0]};
  const double nn = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (!(nn > 0.99 && nn < 1.01)) throw InputError(file, "image orientation is degenerate");
  // The frames' stacking from their own positions, checked as a series' slices are (GDCM's
  // spacing is a signed mean that hides gaps, and 1 where it finds none).
  if (positions.size() != static_cast<std::size_t>(g.dims[2]))
    throw InputError(file, "multi-frame file without a position for every frame (" +
                               std::to_string(positions.size()) + " of " +
                               std::to_string(g.dims[2]) + "): a cine or legacy multi-frame?");
  const Vec3 normal{n[0] / nn, n[1] / nn, n[2] / nn};
  Vec3 step = normal;
  double step_length = im.GetSpacing(2);
  if (positions.size() > 1) {
    std::vector<std::string> names;
    for (std::size_t k = 0; k < positions.size(); ++k)
      names.push_back("frame " + std::to_string(k + 1));
    const dicom::Stack st = dicom::regular_stack(positions, normal, names, file);
    step = st.direction;
    step_length = st.spacing;
  }
  for (unsigned a = 0; a < 3; ++a) {
    g.spacing[a] = a < 2 ? im.GetSpacing(a) : step_length;
    if (!(g.spacing[a] >= 1e-4 && g.spacing[a] <= 1e4)) g.spacing[a] = 1;
    g.origin[a] = positions[0][a];
    g.direction[3 * a + 0] = row[a];
    g.direction[3 * a + 1] = col[a];
    g.direction[3 * a + 2] = step[a];
  }
  Volume v = make_volume(t, g);
  std::vector<std::uint8_t> padded;
  decode(file, im, count, bits, is_signed, im.GetSlope(), im.GetIntercept(), padding, v, 0, padded);
  replace_padding(v, padded);
  return narrowed(std::move(v));
}

/// The reading itself, in the child process of read_dicom.
Volume read_dicom_here(const fs::path& path, const ReadOptions& opt, const Parsing& parsing) {
  silence_gdcm();
  std::error_code ec;
  const bool folder = fs::is_directory(path, ec);
  const fs::path dir = folder ? path : (path.has_parent_path() ? path.parent_path() : ".");
  // A folder is searched with its subfolders (exports nest series in folders); a file stands
  // for its own series, looked for beside it.
  const std::vector<std::string> files = files_in(dir, folder);
  const dicom::Headers headers = scan_headers(files, parsing);
  parsing("", 'A');  // assembling: a death from here on is not a header's
  const std::string self = (dir / path.filename()).string();  // as files_in spells it
  const dicom::SeriesPlan plan = dicom::plan_series(path, folder, self, files.size(), headers);
  if (!plan.multiframe.empty()) return read_multiframe(plan.multiframe, opt, parsing);

  const Geometry& g = plan.geom;
  const std::size_t per_slice = static_cast<std::size_t>(g.dims[0] * g.dims[1]);
  // The volume twice (the child's and the parent's copy, read_dicom), a slice's buffers, and a
  // byte per voxel where there is padding.
  const std::size_t voxels = checked_voxel_count(g.dims, bytes_of(plan.type), plan.subject);
  const bool padding = std::any_of(plan.padding.begin(), plan.padding.end(),
                                   [](const dicom::Padding& p) { return p.on; });
  check_fits_in_memory(plan.subject,
                       2 * voxels * bytes_of(plan.type) + (padding ? voxels : 0) +
                           2 * per_slice * static_cast<std::size_t>(plan.bits_allocated / 8),
                       opt);
  Volume v = make_volume(plan.type, g);
  std::vector<std::uint8_t> padded;  // a byte per voxel, once a slice has padding
  for (std::size_t k = 0; k < plan.slices.size(); ++k) {
    const gdcm::Image im = read_image(plan.slices[k], parsing);
    if (im.GetDimension(0) != g.dims[0] || im.GetDimension(1) != g.dims[1])
      throw InputError(plan.slices[k], "pixel data does not match the header's rows and columns");
    decode(plan.slices[k], im, per_slice, plan.bits_stored, plan.is_signed, plan.slopes[k],
           plan.intercepts[k], plan.padding[k], v, k * per_slice, padded);
  }
  replace_padding(v, padded);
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

[[noreturn]] void child(int fd, const fs::path& path, const ReadOptions& opt) {
  std::string parsing = path.string();  // what an unexpected exception is blamed on
  try {
    const Volume v = read_dicom_here(path, opt, [fd, &parsing](const std::string& f, char phase) {
      if (!f.empty()) parsing = f;
      if (!send(fd, phase, f.data(), f.size())) ::_exit(3);
    });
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
    const std::string m = parsing + std::string(1, '\0') + "cannot read: " + e.what();
    send(fd, 'E', m.data(), m.size());
  }
  ::_exit(0);  // no atexit handlers, no stdio flush: the parent owns those
}

std::string describe_exit(int status) {
  if (WIFSIGNALED(status)) {
    const int sig = WTERMSIG(status);
    const char* name = sig == SIGABRT   ? "SIGABRT"
                       : sig == SIGSEGV ? "SIGSEGV"
                       : sig == SIGKILL ? "SIGKILL: out of memory?"
                                        : nullptr;
    return "signal " + std::to_string(sig) + (name ? std::string(" ") + name : std::string());
  }
  return "exit code " + std::to_string(WEXITSTATUS(status));
}

/// Closes the parent's end of the pipe and reaps the child, however the parent leaves (an
/// allocation failing while the child still writes included: closing first makes the child's
/// write fail, so it exits).
struct ChildGuard {
  int fd;
  pid_t pid;
  int status = 0;
  bool reaped = false;
  void reap() {
    if (reaped) return;
    reaped = true;
    ::close(fd);
    while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
    }
  }
  ~ChildGuard() { reap(); }
};

}  // namespace

// GDCM as Debian builds it keeps its assertions, and a malformed file can trip one (found by
// fuzzing: an abort inside its data element parser), which would take the whole program down.
// So the reading runs in a child process that sends the volume back through a pipe, and if
// GDCM dies, the error names the file it was parsing (a broken file beside a series is not
// skipped: it may be one of its slices).  The volume briefly exists twice (the child's copy and
// the parent's).  Reading from a process with other threads is safe as far as glibc's malloc
// goes (its fork handlers), but a lock another thread holds elsewhere would hang the child.
Volume read_dicom(const fs::path& path, const ReadOptions& opt) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw std::runtime_error(path.string() + ": cannot create a pipe: " + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(fds[0]);
    ::close(fds[1]);
    throw std::runtime_error(path.string() + ": cannot fork to read DICOM: " + std::strerror(err));
  }
  if (pid == 0) {
    ::close(fds[0]);
    // GDCM's failed assertions print multi-line reports: the parent's one line says it.
    const int null = ::open("/dev/null", O_WRONLY);
    if (null >= 0) {
      ::dup2(null, 1);
      ::dup2(null, 2);
    }
    child(fds[1], path, opt);
  }
  ::close(fds[1]);
  ChildGuard guard{fds[0], pid};
  std::string parsing, subject, reason;
  char phase = 0;
  bool error = false;
  std::optional<Volume> volume;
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
      g.anatomical = true;  // patient coordinates: every image carries its orientation
      Volume v = make_volume(static_cast<VoxelType>(h.type), g);
      void* bytes = std::visit([](auto& grid) -> void* { return grid.data.data(); }, v.grid);
      if (len - sizeof h != v.size() * bytes_of(v.type()) ||
          !read_all(fds[0], bytes, v.size() * bytes_of(v.type())))
        break;
      volume = std::move(v);
    } else {
      std::string m(len, '\0');
      if (!read_all(fds[0], m.data(), m.size())) break;
      if (type == 'F' || type == 'P' || type == 'A') {
        phase = type;
        if (!m.empty()) parsing = m;
      } else if (type == 'E') {
        const std::size_t nul = m.find('\0');
        subject = m.substr(0, nul);
        reason = nul == std::string::npos ? std::string() : m.substr(nul + 1);
        error = true;
      }
    }
  }
  guard.reap();
  if (volume) return std::move(*volume);
  if (error) throw InputError(subject, reason);
  const bool killed = WIFSIGNALED(guard.status) && WTERMSIG(guard.status) == SIGKILL;
  if (killed || phase == 'A' || parsing.empty())
    throw InputError(path.string(), "reading stopped (" + describe_exit(guard.status) + ")");
  throw InputError(parsing, "malformed DICOM data: GDCM stopped while parsing it (" +
                                describe_exit(guard.status) + ")");
}

bool looks_like_dicom(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  char head[132] = {};
  in.read(head, sizeof head);
  return in.gcount() == 132 && std::memcmp(head + 128, "DICM", 4) == 0;
}

}  // namespace strata::detail
