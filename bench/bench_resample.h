#pragma once
// Resampling a volume and its parametrization to another grid over the same box, for the
// renderer benchmarks' large-volume rows (the 512^3 on a GPU machine): the intensities
// trilinearly, the uvw through the seam-aware filter of the ray caster (cpu_sampler.h), so that
// the resampled texturing looks like the original's.  Slabs of z run on all cores; each voxel is
// computed alone, so the result does not depend on the thread count.
#include <algorithm>
#include <cstdint>
#include <thread>
#include <vector>

#include "strata/render/cpu_sampler.h"
#include "strata/render/uvw.h"
#include "strata/volume/grid.h"
#include "strata/volume/resample.h"

namespace strata::bench {

/// Calls f(i, j, k, tc) for every voxel of `dims`, tc its centre in texture coordinates.
template <class F>
void for_each_voxel_parallel(const Index3& dims, F&& f) {
  const int threads = int(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t)
    pool.emplace_back([&, t] {
      for (std::int64_t k = t; k < dims[2]; k += threads)
        for (std::int64_t j = 0; j < dims[1]; ++j)
          for (std::int64_t i = 0; i < dims[0]; ++i)
            f(i, j, k,
              render::Vec3f{float((double(i) + 0.5) / double(dims[0])),
                            float((double(j) + 0.5) / double(dims[1])),
                            float((double(k) + 0.5) / double(dims[2]))});
    });
  for (auto& th : pool) th.join();
}

inline Grid<float> resample_volume(const Grid<float>& v, const Index3& dims) {
  Grid<float> r;
  r.geom = regridded(v.geom, dims);
  r.data.resize(r.geom.voxel_count());
  for_each_voxel_parallel(dims, [&](auto i, auto j, auto k, const render::Vec3f& tc) {
    r.data[r.geom.linear(i, j, k)] = render::sample_volume(v, tc);
  });
  return r;
}

inline render::UvwVolume resample_uvw(const render::UvwVolume& uvw, const Index3& dims,
                                      float tau = 0.5f) {
  render::UvwVolume r;
  r.geom = regridded(uvw.geom, dims);
  r.data.resize(r.geom.voxel_count());
  for_each_voxel_parallel(dims, [&](auto i, auto j, auto k, const render::Vec3f& tc) {
    // Not unwrapped: the resampled values stay in [0, 1], as the uvw file's must.
    const render::UvwSample q =
        render::sample_uvw(uvw, tc, render::UvwFilter::seam_aware, tau, /*unwrap=*/false);
    r.data[r.geom.linear(i, j, k)] = q.valid
                                         ? std::array<float, 4>{q.uvw[0], q.uvw[1], q.uvw[2], 1.0f}
                                         : std::array<float, 4>{0, 0, 0, 0};
  });
  return r;
}

}  // namespace strata::bench
