#pragma once
// Topology of an object mask: components, cavities, handles (Betti numbers b0, b2, b1).
//
// Why: the paper's volume parametrization maps a genus-0 object (one component, no cavity, no
// handle) to its canonical domain; the seam tree cuts a genus-0 surface into a disk.  Any other
// topology must be rejected up front with a message saying how to clean the mask.
//
// The object is the union of the closed unit cubes of its voxels.  Its Euler characteristic is
// counted exactly on that cubical complex (V - E + F - C).  Closed cubes touching at an edge or a
// corner are connected, so components are 26-connected and the background is 6-connected (the
// consistent digital-topology pair).  Outside the grid is background.
#include <cstddef>
#include <string>
#include <vector>

#include "strata/volume/grid.h"

namespace strata {

struct Topology {
  int components = 0;   ///< b0: 26-connected object components
  int cavities = 0;     ///< b2: 6-connected background components not reaching the outside
  int handles = 0;      ///< b1 = b0 + b2 - euler: total genus (tunnels through the object)
  long long euler = 0;  ///< Euler characteristic of the union of closed voxel cubes
  std::vector<std::size_t> component_sizes;  ///< voxels per component, in scan order
  bool genus0() const { return components == 1 && cavities == 0 && handles == 0; }
};

/// Euler characteristic of the union of the closed cubes of the voxels with m != 0.  O(N) time,
/// no extra memory: every cell is counted once at its lowest corner vertex.
long long euler_characteristic(const Mask& m);

Topology analyze_topology(const Mask& m);

/// Throws InputError(subject, reason) unless t is genus 0 (one component, no cavity, no handle);
/// the reason lists every problem found and the CLI option that addresses it (`close_radius`:
/// the --close already applied, so that the hint asks for more; `otherwise`: what else to try
/// for a handle, after --close; `sealing_close`: the --close found to seal the handles, 0 when
/// none up to 64 does, -1 when not looked for: the hint then doubles close_radius).
void require_genus0(const Topology& t, const std::string& subject, int close_radius = 0,
                    const std::string& otherwise = "another isovalue", int sealing_close = -1);

}  // namespace strata
