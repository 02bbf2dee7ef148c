#include "strata/render/uvw.h"

#include <cstring>
#include <fstream>
#include <sstream>

#include "strata/util/atomic_file.h"
#include "strata/util/error.h"

namespace strata::render {

void write_uvw(const std::filesystem::path& path, const UvwVolume& uvw) {
  const Geometry& g = uvw.geom;
  std::ostringstream h;
  h.precision(17);
  h << "NRRD0004\n# strata uvw parametrization: u, v, w, valid\ntype: float\ndimension: 4\n"
    << "sizes: 4 " << g.dims[0] << " " << g.dims[1] << " " << g.dims[2] << "\n"
    << "kinds: vector domain domain domain\nspace: left-posterior-superior\n"
    << "space directions: none";
  for (int a = 0; a < 3; ++a)
    h << " (" << g.direction[0 * 3 + a] * g.spacing[a] << ","
      << g.direction[1 * 3 + a] * g.spacing[a] << "," << g.direction[2 * 3 + a] * g.spacing[a]
      << ")";
  h << "\nspace origin: (" << g.origin[0] << "," << g.origin[1] << "," << g.origin[2] << ")\n"
    << "endian: little\nencoding: raw\n\n";
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    std::ofstream f(tmp, std::ios::binary);
    const std::string head = h.str();
    f.write(head.data(), std::streamsize(head.size()));
    f.write(reinterpret_cast<const char*>(uvw.data.data()),
            std::streamsize(uvw.data.size() * sizeof(uvw.data[0])));
    if (!f) throw InputError(path.string(), "cannot write");
  });
}

UvwVolume read_uvw(const std::filesystem::path& path) {
  const std::string name = path.string();
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(name, "cannot open uvw volume");
  std::string line;
  std::getline(f, line);
  if (line.rfind("NRRD", 0) != 0) throw InputError(name, "not a NRRD file");
  UvwVolume out;
  bool sizes = false;
  while (std::getline(f, line) && !line.empty()) {
    if (line[0] == '#') continue;
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = line.substr(0, colon), val = line.substr(colon + 1);
    std::istringstream in(val);
    if (key == "type" && val != " float")
      throw InputError(name, "uvw volume must be float, not" + val);
    if (key == "encoding" && val != " raw")
      throw InputError(name, "uvw volume must be raw, not" + val);
    if (key == "endian" && val != " little")
      throw InputError(name, "uvw volume must be little endian");
    if (key == "sizes") {
      int comps = 0;
      in >> comps >> out.geom.dims[0] >> out.geom.dims[1] >> out.geom.dims[2];
      if (!in || comps != 4) throw InputError(name, "uvw volume must have sizes 4 X Y Z");
      sizes = true;
    }
  }
  if (!sizes) throw InputError(name, "no sizes in the uvw header");
  const std::size_t n = checked_voxel_count(out.geom.dims, 16, name);
  out.data.resize(n);
  f.read(reinterpret_cast<char*>(out.data.data()), std::streamsize(n * 16));
  if (!f) throw InputError(name, "uvw data is shorter than the header says");
  return out;
}

}  // namespace strata::render
