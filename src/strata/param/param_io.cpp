// NAME.uvw.nrrd through teem: see param_io.h.
#include "strata/param/param_io.h"

#include <teem/nrrd.h>

#include <cmath>
#include <memory>
#include <string>

#include "strata/util/atomic_file.h"
#include "strata/util/error.h"

namespace strata {

namespace {

std::string teem_message() {
  char* err = biffGetDone(NRRD);
  std::string s = err ? err : "unknown teem error";
  free(err);
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  const auto nl = s.rfind('\n');
  if (nl != std::string::npos) s = s.substr(nl + 1);
  const auto colon = s.find(": ");
  if (!s.empty() && s[0] == '[' && colon != std::string::npos) s = s.substr(colon + 2);
  return s;
}

struct NrrdDeleter {
  void operator()(Nrrd* n) const { nrrdNuke(n); }
};
struct NioDeleter {
  void operator()(NrrdIoState* n) const { nrrdIoStateNix(n); }
};

}  // namespace

std::filesystem::path sidecar_path(const std::filesystem::path& volume_path) {
  std::filesystem::path p = volume_path;
  return p.replace_extension(".json");  // NAME.uvw.nrrd -> NAME.uvw.json
}

void write_param(const std::filesystem::path& path, const ParamVolume& p) {
  const Geometry& g = p.geom;
  const std::size_t n = g.voxel_count();
  if (p.u.size() != n || p.v.size() != n || p.w.size() != n || p.valid.size() != n)
    throw InputError(path.string(), "the parametrization volume does not fill its grid");
  std::vector<float> data(4 * n);
  for (std::size_t i = 0; i < n; ++i) {
    data[4 * i + 0] = p.u[i];
    data[4 * i + 1] = p.v[i];
    data[4 * i + 2] = p.w[i];
    data[4 * i + 3] = p.valid[i] ? 1.f : 0.f;
  }
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    std::unique_ptr<Nrrd, NrrdDeleter> nr(nrrdNew());
    size_t sizes[4] = {4, static_cast<size_t>(g.dims[0]), static_cast<size_t>(g.dims[1]),
                       static_cast<size_t>(g.dims[2])};
    if (nrrdWrap_nva(nr.get(), data.data(), nrrdTypeFloat, 4, sizes))
      throw InputError(path.string(), teem_message());
    // As the scan's own file said: patient axes (LPS) or none (volume/io.h).
    nr->space = g.anatomical ? nrrdSpaceLeftPosteriorSuperior : nrrdSpace3DRightHanded;
    nr->spaceDim = 3;
    nr->axis[0].kind = nrrdKindVector;
    nr->axis[0].label = airStrdup("u v w valid");
    for (int r = 0; r < 3; ++r) nr->axis[0].spaceDirection[r] = AIR_NAN;
    for (int a = 0; a < 3; ++a) {
      for (int r = 0; r < 3; ++r)
        nr->axis[a + 1].spaceDirection[r] = g.direction[3 * r + a] * g.spacing[a];
      nr->axis[a + 1].kind = nrrdKindDomain;
      nr->spaceOrigin[a] = g.origin[a];
    }
    nrrdKeyValueAdd(nr.get(), "strata", "uvw parametrization volume: u v w valid per voxel");
    std::unique_ptr<NrrdIoState, NioDeleter> nio(nrrdIoStateNew());
    nio->encoding = nrrdEncodingGzip;
    nio->zlibLevel = 6;
    const int rc = nrrdSave(tmp.c_str(), nr.get(), nio.get());
    nr->data = nullptr;  // owned by `data`
    if (rc) throw InputError(path.string(), teem_message());
  });
}

ParamVolume read_param(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path.string(), "no such file");
  std::unique_ptr<Nrrd, NrrdDeleter> nr(nrrdNew());
  if (nrrdLoad(nr.get(), path.c_str(), nullptr)) throw InputError(path.string(), teem_message());
  // 4 components: Strata's own (u v w valid).  3: another tool's u v w, NaN outside the object.
  const std::size_t comps = nr->dim == 4 ? nr->axis[0].size : 0;
  if ((comps != 4 && comps != 3) || nr->type != nrrdTypeFloat)
    throw InputError(path.string(),
                     "not a parametrization volume (expected 4 float components per voxel, u v w "
                     "valid, or 3, u v w with NaN outside the object)");
  ParamVolume p;
  Geometry& g = p.geom;
  const bool ras = nr->space == nrrdSpaceRightAnteriorSuperior;
  g.anatomical = ras || nr->space == nrrdSpaceLeftPosteriorSuperior;
  for (int a = 0; a < 3; ++a) {
    g.dims[a] = static_cast<std::int64_t>(nr->axis[a + 1].size);
    const double* d = nr->axis[a + 1].spaceDirection;
    if (nr->spaceDim == 3 && std::isfinite(d[0])) {
      const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      if (!(len > 0)) throw InputError(path.string(), "a space direction has zero length");
      g.spacing[a] = len;
      for (int r = 0; r < 3; ++r) g.direction[3 * r + a] = (ras && r < 2 ? -d[r] : d[r]) / len;
      g.origin[a] = ras && a < 2 ? -nr->spaceOrigin[a] : nr->spaceOrigin[a];
    } else {
      g.spacing[a] = std::isfinite(nr->axis[a + 1].spacing) ? nr->axis[a + 1].spacing : 1.0;
    }
  }
  const std::size_t n = g.voxel_count();
  const auto* data = static_cast<const float*>(nr->data);
  p.u.resize(n);
  p.v.resize(n);
  p.w.resize(n);
  p.valid.resize(n);
  std::size_t valid = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const float* c = data + comps * i;
    const bool inside = comps == 4
                            ? c[3] > 0.5f
                            : std::isfinite(c[0]) && std::isfinite(c[1]) && std::isfinite(c[2]);
    p.valid[i] = inside ? 1 : 0;
    valid += inside ? 1 : 0;
    // A 3-component file's NaN outside the object becomes 0; a 4-component file reads back as
    // written.
    const bool keep = comps == 4 || inside;
    p.u[i] = keep ? c[0] : 0.0f;
    p.v[i] = keep ? c[1] : 0.0f;
    p.w[i] = keep ? c[2] : 0.0f;
    if (comps == 3 && inside)
      for (int k = 0; k < 3; ++k)
        if (c[k] < -1e-4f || c[k] > 1 + 1e-4f)
          throw InputError(path.string(), std::string("component ") + "uvw"[k] + " is " +
                                              std::to_string(c[k]) + " at voxel " +
                                              std::to_string(i) +
                                              ": u, v and w must lie in [0, 1]");
  }
  if (comps == 3 && valid == n)
    throw InputError(path.string(),
                     "3 components and no NaN: mark the voxels outside the object with NaN (or "
                     "write a 4th component, 1 inside and 0 outside)");
  return p;
}

}  // namespace strata
