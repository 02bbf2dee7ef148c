#pragma once
// The outer mask: which voxels belong to the object being parametrized.
//
// Why: the paper's pipeline starts from a binary object; its boundary is what the texturing is
// aware of, and the mask feeds the skeleton and the seam tree.  The object is chosen by an outer
// spec on the command line (--outer iso:400, range:300:1200, label:3, mask:seg.nrrd), then cleaned
// (clean_mask) and checked to be genus 0 (topology.h).
#include <string>
#include <string_view>

#include "strata/volume/grid.h"

namespace strata {

/// How to pick the object's voxels.
struct OuterSpec {
  enum class Kind { iso, range, label, mask } kind = Kind::iso;
  double a = 0, b = 0;  ///< iso: a = V; range: [a, b]; label: a = N
  std::string file;     ///< mask, label:N:FILE: the other file's path (empty: the scan itself)
  std::string text;     ///< the spec as written (error messages name it)
};

/// Parses "iso:V" (value >= V), "range:A:B" (A <= value <= B, needs A <= B), "label:N" (value ==
/// N, N an integer), "label:N:FILE" (value == N in another file, a label map) or "mask:FILE"
/// (the nonzero voxels of another file); FILE may contain ':'.  A spec with a file sets `file`.
/// Throws InputError(text, reason) naming what is wrong and the accepted forms.
OuterSpec parse_spec(std::string_view text);

/// The object mask (1 inside) on v's geometry.  For iso/range/label, v is the data volume; NaN
/// voxels are outside.  For kind mask, v is the mask file's volume (loaded by the caller) and its
/// nonzero voxels are inside.  Throws InputError(spec.text, ...) when no voxel is inside, naming
/// the volume's value range: an empty object is never useful downstream.
Mask classify(const Volume& v, const OuterSpec& spec);

/// Mask cleaning, each step optional (CLI: --close R, --open R, --fill-cavities, --largest).
struct MaskOptions {
  bool largest = false;
  bool fill_cavities = false;
  int open_radius = 0;
  int close_radius = 0;
};

/// Applies, in this order: close, open, fill cavities, largest component.
///  - close first: bridge gaps and pinholes from thresholding noise before anything is removed;
///  - open next: cut thin spurs and bridges, on the already bridged object (opening first would
///    widen the very gaps closing is asked to fill);
///  - fill cavities after the morphology, since closing and opening can create or destroy
///    cavities, and before the component step so islands floating inside a cavity join the shell
///    instead of being discarded;
///  - largest last: the earlier steps can split (open) or merge components, and dropping
///    components cannot create a cavity, so the result has one component and no cavity (handles
///    are left to the topology check).
Mask clean_mask(Mask m, const MaskOptions& o);

}  // namespace strata
