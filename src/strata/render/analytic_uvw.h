#pragma once
// Analytic <u,v,w> parametrizations of the phantoms with a natural one, standing in for the
// computed parametrization (steps 1-5) in renderer tests and the demo:
//   sphere, onion: spherical coordinates about the centre, u = azimuth / 2pi (seam at azimuth 0,
//                  the +x half plane), v = polar angle / pi (from +z), w = r / R (R the outer
//                  radius)
//   cylinder:      cylindrical about the axis, u = angle / 2pi (seam at angle 0), v = height along
//                  the axis over the cylinder's length, w = radius / R
// valid = 1 inside the outer object (the phantom's outer signed distance <= 0.5 voxel), else 0.
#include "strata/render/uvw.h"
#include "strata/volume/phantom.h"

namespace strata::render {

/// Throws InputError("uvw", ...) for kinds without an analytic parametrization.
UvwVolume analytic_uvw(PhantomKind kind, const PhantomOptions& opt);

}  // namespace strata::render
