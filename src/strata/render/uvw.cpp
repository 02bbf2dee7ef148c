#include "strata/render/uvw.h"

#include "strata/param/param_io.h"

namespace strata::render {

// The file is the parametrization pipeline's own (param_io.h: `strata parametrize` writes it), so
// the renderer reads computed and analytic parametrizations alike.

void write_uvw(const std::filesystem::path& path, const UvwVolume& uvw) {
  ParamVolume p;
  p.geom = uvw.geom;
  const std::size_t n = uvw.data.size();
  p.u.resize(n);
  p.v.resize(n);
  p.w.resize(n);
  p.valid.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    p.u[i] = uvw.data[i][0];
    p.v[i] = uvw.data[i][1];
    p.w[i] = uvw.data[i][2];
    p.valid[i] = uvw.data[i][3] > 0.5f ? 1 : 0;
  }
  write_param(path, p);
}

UvwVolume read_uvw(const std::filesystem::path& path) { return to_uvw(read_param(path)); }

UvwVolume to_uvw(const ParamVolume& p) {
  UvwVolume out;
  out.geom = p.geom;
  out.data.resize(p.u.size());
  for (std::size_t i = 0; i < out.data.size(); ++i)
    out.data[i] = {p.u[i], p.v[i], p.w[i], p.valid[i] ? 1.0f : 0.0f};
  return out;
}

}  // namespace strata::render
