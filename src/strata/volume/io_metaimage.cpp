// MetaImage (.mha with the data in the same file, .mhd with a separate data file), as written by
// ITK, 3D Slicer and ParaView.  Parsed here because MetaIO is not packaged on its own in Debian
// (ITK and VTK bundle private copies); the format is a short "Key = Value" header.
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <vector>

#include "strata/util/error.h"
#include "strata/volume/io.h"
#include "strata/volume/orientation.h"

namespace strata::detail {

namespace fs = std::filesystem;

namespace {

struct MetaHeader {
  std::map<std::string, std::string> fields;  // keys as written
  std::size_t data_offset = 0;                // in the header file, for LOCAL data
};

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r\n");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r\n");
  return s.substr(b, e - b + 1);
}

MetaHeader parse_header(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path.string(), "cannot open for reading");
  MetaHeader h;
  std::string line;
  std::size_t lines = 0;
  while (std::getline(in, line)) {
    if (++lines > 200) throw InputError(path.string(), "no ElementDataFile in the first 200 lines");
    const auto eq = line.find('=');
    if (eq == std::string::npos) {
      if (trim(line).empty()) continue;
      throw InputError(path.string(),
                       "header line " + std::to_string(lines) + " is not \"Key = Value\"");
    }
    const std::string key = trim(line.substr(0, eq));
    h.fields[key] = trim(line.substr(eq + 1));
    if (key == "ElementDataFile") {
      h.data_offset = static_cast<std::size_t>(in.tellg());
      return h;
    }
  }
  throw InputError(path.string(), "MetaImage header has no ElementDataFile line");
}

const std::string* field(const MetaHeader& h, std::initializer_list<const char*> names) {
  for (const char* n : names)
    if (auto it = h.fields.find(n); it != h.fields.end()) return &it->second;
  return nullptr;
}

std::vector<double> numbers(const fs::path& path, const std::string& key, const std::string& text,
                            std::size_t count) {
  std::istringstream ss(text);
  std::vector<double> out;
  double x;
  while (ss >> x) out.push_back(x);
  if (out.size() != count || !ss.eof())
    throw InputError(path.string(), key + " must have " + std::to_string(count) +
                                        " numbers, got \"" + text + "\"");
  for (double v : out)
    if (!std::isfinite(v)) throw InputError(path.string(), key + " has a value that is not finite");
  return out;
}

bool truthy(const std::string& s) { return s == "True" || s == "true" || s == "TRUE" || s == "1"; }

VoxelType element_type(const fs::path& path, const std::string& t) {
  static const std::map<std::string, VoxelType> types{
      {"MET_UCHAR", VoxelType::u8},  {"MET_CHAR", VoxelType::i8},   {"MET_USHORT", VoxelType::u16},
      {"MET_SHORT", VoxelType::i16}, {"MET_UINT", VoxelType::u32},  {"MET_INT", VoxelType::i32},
      {"MET_FLOAT", VoxelType::f32}, {"MET_DOUBLE", VoxelType::f64}};
  auto it = types.find(t);
  if (it == types.end())
    throw InputError(path.string(), "ElementType \"" + t + "\" is not supported");
  return it->second;
}

std::string read_bytes(const fs::path& p, std::size_t offset, const fs::path& header) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw InputError(header.string(), "missing data file " + p.string());
  in.seekg(0, std::ios::end);
  const auto size = static_cast<std::size_t>(in.tellg());
  if (offset > size)
    throw InputError(header.string(), "data offset beyond the end of " + p.string());
  in.seekg(static_cast<std::streamoff>(offset));
  std::string out(size - offset, '\0');
  in.read(out.data(), static_cast<std::streamsize>(out.size()));
  return out;
}

void inflate_into(const fs::path& path, const std::string& in, unsigned char* out,
                  std::size_t bytes) {
  z_stream zs{};
  // 15 + 32: accept zlib and gzip streams (MetaIO writes zlib).
  if (inflateInit2(&zs, 15 + 32) != Z_OK) throw InputError(path.string(), "cannot start zlib");
  zs.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(in.data()));
  std::size_t in_left = in.size(), out_done = 0;
  int rc = Z_OK;
  while (rc == Z_OK && out_done < bytes) {
    const uInt in_chunk = static_cast<uInt>(std::min<std::size_t>(in_left, 1u << 30));
    const uInt out_chunk = static_cast<uInt>(std::min<std::size_t>(bytes - out_done, 1u << 30));
    zs.avail_in = in_chunk;
    zs.next_out = out + out_done;
    zs.avail_out = out_chunk;
    rc = inflate(&zs, Z_NO_FLUSH);
    in_left -= in_chunk - zs.avail_in;
    out_done += out_chunk - zs.avail_out;
    if (rc == Z_BUF_ERROR && in_left == 0) break;
  }
  inflateEnd(&zs);
  if (rc != Z_OK && rc != Z_STREAM_END && !(rc == Z_BUF_ERROR && out_done == bytes))
    throw InputError(path.string(), std::string("corrupt zlib data (") +
                                        (zs.msg ? zs.msg : "inflate failed") + ")");
  if (out_done < bytes)
    throw InputError(path.string(), "compressed data is truncated: got " +
                                        std::to_string(out_done) + " of " + std::to_string(bytes) +
                                        " bytes");
}

}  // namespace

Volume read_metaimage(const fs::path& path, const ReadOptions& opt) {
  const MetaHeader h = parse_header(path);
  if (auto* ot = field(h, {"ObjectType"}); ot && *ot != "Image")
    throw InputError(path.string(), "ObjectType is " + *ot + ", expected Image");
  const std::string* ndims_s = field(h, {"NDims"});
  if (!ndims_s) throw InputError(path.string(), "MetaImage header has no NDims");
  const int ndims = std::atoi(ndims_s->c_str());
  if (ndims != 3 && ndims != 2)
    throw InputError(path.string(), "NDims = " + *ndims_s + "; Strata reads 2D or 3D volumes");
  const auto nd = static_cast<std::size_t>(ndims);
  const std::string* dimsize = field(h, {"DimSize"});
  if (!dimsize) throw InputError(path.string(), "MetaImage header has no DimSize");
  if (auto* ch = field(h, {"ElementNumberOfChannels"}); ch && std::atoi(ch->c_str()) != 1)
    throw InputError(path.string(), "ElementNumberOfChannels = " + *ch + "; only scalar volumes");
  const std::string* et = field(h, {"ElementType"});
  if (!et) throw InputError(path.string(), "MetaImage header has no ElementType");
  const VoxelType type = element_type(path, *et);

  Geometry g;
  const auto ds = numbers(path, "DimSize", *dimsize, nd);
  for (std::size_t a = 0; a < 3; ++a) {
    if (a < nd && (ds[a] != std::floor(ds[a]) || ds[a] > 9e18))
      throw InputError(path.string(), "DimSize must be whole numbers");
    g.dims[a] = a < nd ? static_cast<std::int64_t>(ds[a]) : 1;
  }
  if (auto* s = field(h, {"ElementSpacing", "ElementSize"})) {
    const auto sp = numbers(path, "ElementSpacing", *s, nd);
    for (std::size_t a = 0; a < nd; ++a) {
      if (!(sp[a] > 0)) throw InputError(path.string(), "ElementSpacing must be positive");
      g.spacing[a] = sp[a];
    }
  }
  if (auto* o = field(h, {"Offset", "Origin", "Position"})) {
    const auto off = numbers(path, "Offset", *o, nd);
    for (std::size_t a = 0; a < nd; ++a) g.origin[a] = off[a];
  }
  // ITK writes the LPS convention as "RAI" (the directions its axes come from); a file without
  // the field names no patient axes.
  g.anatomical = field(h, {"AnatomicalOrientation"}) != nullptr;
  if (auto* m = field(h, {"TransformMatrix", "Rotation", "Orientation"})) {
    // MetaIO lists the direction of each axis in turn (ITK's MetaImageIO reads it so).
    const auto tm = numbers(path, "TransformMatrix", *m, nd * nd);
    for (std::size_t c = 0; c < nd; ++c)
      for (std::size_t r = 0; r < nd; ++r) g.direction[3 * r + c] = tm[c * nd + r];
  }
  const std::size_t width = bytes_of(type);
  const std::size_t bytes = checked_voxel_count(g.dims, width, path.string()) * width;
  check_fits_in_memory(path, bytes, opt);

  bool msb = false;
  if (auto* b = field(h, {"BinaryDataByteOrderMSB", "ElementByteOrderMSB"})) msb = truthy(*b);
  if (auto* b = field(h, {"BinaryData"}); b && !truthy(*b))
    throw InputError(path.string(), "ASCII MetaImage data (BinaryData = False) is not supported");
  const bool compressed = field(h, {"CompressedData"}) && truthy(*field(h, {"CompressedData"}));
  const std::string& datafile = h.fields.at("ElementDataFile");
  long header_size = 0;
  if (auto* hs = field(h, {"HeaderSize"})) header_size = std::atol(hs->c_str());

  std::string raw;
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  if (datafile == "LOCAL") {
    raw = read_bytes(path, h.data_offset, path);
  } else if (datafile.rfind("LIST", 0) == 0 || datafile.find('%') != std::string::npos) {
    throw InputError(path.string(),
                     "ElementDataFile lists and patterns are not supported; "
                     "use one data file");
  } else {
    fs::path p(datafile);
    if (!p.is_absolute()) p = dir / p;
    std::error_code ec;
    if (!fs::is_regular_file(p, ec))
      throw InputError(path.string(), "missing data file " + p.string());
    std::size_t offset = 0;
    if (header_size > 0) offset = static_cast<std::size_t>(header_size);
    raw = read_bytes(p, offset, path);
    if (header_size == -1 && !compressed && raw.size() >= bytes)
      raw = raw.substr(raw.size() - bytes);
  }

  Volume v = make_volume(type, g);
  auto* out = std::visit(
      [](auto& grid) { return reinterpret_cast<unsigned char*>(grid.data.data()); }, v.grid);
  if (compressed) {
    if (auto* cs = field(h, {"CompressedDataSize"})) {
      const long long n = std::atoll(cs->c_str());
      if (n > 0 && static_cast<std::size_t>(n) < raw.size())
        raw.resize(static_cast<std::size_t>(n));
    }
    inflate_into(path, raw, out, bytes);
  } else {
    if (raw.size() < bytes)
      throw InputError(path.string(), "data is truncated: " + std::to_string(raw.size()) +
                                          " bytes but DimSize and ElementType need " +
                                          std::to_string(bytes));
    if (raw.size() > bytes)
      throw InputError(path.string(), "data has " + std::to_string(raw.size()) +
                                          " bytes but DimSize and ElementType need " +
                                          std::to_string(bytes));
    std::memcpy(out, raw.data(), bytes);
  }
  if (msb != host_is_big_endian()) swap_bytes(out, bytes / width, width);
  return v;
}

namespace {

const char* met_type(VoxelType t) {
  switch (t) {
    case VoxelType::u8:
      return "MET_UCHAR";
    case VoxelType::i8:
      return "MET_CHAR";
    case VoxelType::u16:
      return "MET_USHORT";
    case VoxelType::i16:
      return "MET_SHORT";
    case VoxelType::u32:
      return "MET_UINT";
    case VoxelType::i32:
      return "MET_INT";
    case VoxelType::f32:
      return "MET_FLOAT";
    case VoxelType::f64:
      return "MET_DOUBLE";
  }
  return "MET_OTHER";
}

std::string compress(const fs::path& path, const unsigned char* data, std::size_t bytes) {
  uLongf cap = compressBound(static_cast<uLong>(bytes));
  std::string out(cap, '\0');
  if (compress2(reinterpret_cast<Bytef*>(out.data()), &cap, data, static_cast<uLong>(bytes), 6) !=
      Z_OK)
    throw InputError(path.string(), "zlib compression failed");
  out.resize(cap);
  return out;
}

void write_file(const fs::path& final_path, const fs::path& p, const std::string& head,
                const std::string& body) {
  std::ofstream out(p, std::ios::binary);
  out << head;
  out.write(body.data(), static_cast<std::streamsize>(body.size()));
  out.flush();
  if (!out) throw InputError(final_path.string(), "cannot write " + p.string());
}

}  // namespace

void write_metaimage(const fs::path& final_path, const fs::path& tmp, const Volume& v,
                     const WriteOptions& opt) {
  const Geometry& g = v.geom();
  const std::size_t width = bytes_of(v.type());
  const std::size_t bytes = v.size() * width;
  const auto* data = std::visit(
      [](const auto& grid) { return reinterpret_cast<const unsigned char*>(grid.data.data()); },
      v.grid);
  std::string body = opt.compress ? compress(final_path, data, bytes)
                                  : std::string(reinterpret_cast<const char*>(data), bytes);

  std::ostringstream h;
  h.precision(17);
  h << "ObjectType = Image\nNDims = 3\nBinaryData = True\n";
  h << "BinaryDataByteOrderMSB = " << (host_is_big_endian() ? "True" : "False") << "\n";
  h << "CompressedData = " << (opt.compress ? "True" : "False") << "\n";
  if (opt.compress) h << "CompressedDataSize = " << body.size() << "\n";
  h << "TransformMatrix =";
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) h << ' ' << g.direction[3 * r + c];
  if (g.anatomical) {
    // ITK's letters name where each axis comes from, the opposite of where it points: the
    // identity (LPS) is "RAI".
    std::string from = orientation_code(g.direction);
    for (char& c : from)
      c = c == 'L' ? 'R' : c == 'R' ? 'L' : c == 'P' ? 'A' : c == 'A' ? 'P' : c == 'S' ? 'I' : 'S';
    h << "\nAnatomicalOrientation = " << from;
  }
  h << "\nOffset = " << g.origin[0] << ' ' << g.origin[1] << ' ' << g.origin[2] << "\n";
  h << "ElementSpacing = " << g.spacing[0] << ' ' << g.spacing[1] << ' ' << g.spacing[2] << "\n";
  h << "DimSize = " << g.dims[0] << ' ' << g.dims[1] << ' ' << g.dims[2] << "\n";
  h << "ElementType = " << met_type(v.type()) << "\n";
  if (final_path.extension() == ".mha") {
    h << "ElementDataFile = LOCAL\n";
    write_file(final_path, tmp, h.str(), body);
    return;
  }
  // .mhd: the data goes to NAME.raw or NAME.zraw beside it, written first and renamed into place.
  const std::string data_name = final_path.stem().string() + (opt.compress ? ".zraw" : ".raw");
  const fs::path data_final = final_path.parent_path() / data_name;
  const fs::path data_tmp = tmp.parent_path() / (tmp.filename().string() + ".data");
  write_file(final_path, data_tmp, "", body);
  std::error_code ec;
  fs::rename(data_tmp, data_final, ec);
  if (ec) {
    fs::remove(data_tmp, ec);
    throw InputError(final_path.string(), "cannot write data file " + data_final.string());
  }
  h << "ElementDataFile = " << data_name << "\n";
  write_file(final_path, tmp, h.str(), "");
}

}  // namespace strata::detail
