#pragma once
// Step 2 of the paper (§3.2): the volumetric cut.  From the skeleton tree, the seam tree on the
// outer surface, the cut geometry between them, and the spring lattice of §3.3 with every spring
// that crosses the cut removed: the cut opens the object (so it unfolds into the parameter cube)
// without splitting it.
#include <filesystem>

#include "strata/cut/cut_geometry.h"
#include "strata/cut/seam_tree.h"
#include "strata/cut/spring_lattice.h"
#include "strata/util/progress.h"

namespace strata {

struct CutOptions {
  SeamOptions seam{};
};

struct Cut {
  SeamTree seam;
  CutGeometry geometry;
  SpringLattice lattice;
  bool isomorphic = false;
  std::size_t springs_restored = 0;  ///< springs given back to pockets cut off (reattach_pockets)
  double seconds_seam = 0, seconds_geometry = 0, seconds_lattice = 0;
  double seconds() const { return seconds_seam + seconds_geometry + seconds_lattice; }
};

/// The whole step.  Throws InputError("seam tree", ...) when no seam tree isomorphic to the
/// skeleton tree exists on this surface, and InputError("cut", ...) when the cut would split the
/// lattice into several pieces.
Cut volumetric_cut(const Mask& outer, const SkeletonTree& skeleton, const CutOptions& opt = {},
                   const ProgressFn& progress = {});

/// The seam tree as VTK polydata (seam nodes as vertices, one line per seam path), for ParaView.
void write_seam_vtp(const std::filesystem::path& path, const SeamTree& seam, const Geometry& geom);

}  // namespace strata
