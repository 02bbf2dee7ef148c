#pragma once
// The whole pipeline of §3 on one object mask: skeleton tree (step 1), volumetric cut (step 2),
// and the parametrization (steps 3-5), with one progress callback, the seconds of each stage,
// and the report that goes into NAME.uvw.json.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "strata/cut/volumetric_cut.h"
#include "strata/param/parametrize.h"
#include "strata/skeleton/curve_skeleton.h"

namespace strata {

struct PipelineOptions {
  SkeletonOptions skeleton{};
  CutOptions cut{};
  ParamOptions param{};
  /// §5.1: compute the skeleton from the innermost layer of interest (the one with the fewest
  /// voxels inside the outer object) instead of from the outer object.
  bool skeleton_from_layer = false;
  /// A warning suggests skeleton_from_layer when more than this fraction of the skeleton's voxels
  /// lies outside the innermost layer.
  double outside_warning_fraction = 0.02;
  /// Reject an outer object that is not genus 0 (require_genus0: one component, no cavity, no
  /// handle) before any work.  False only where the caller has just checked the same mask (the
  /// CLI does, with hints that name its options).
  bool check_genus0 = true;
  /// Choose step 1's opening radius for this object (strata parametrize --skeleton-open auto):
  /// steps 1-3 with skeleton.open_radius, then with each larger radius of open_radii in turn,
  /// until one gives a seam tree, a cut and an outer surface whose map folds over (surface_fold)
  /// at most fold_limit.  Small radii keep the skeleton's branches; where the skeleton tree
  /// forks close together, or its leaves end on a face that the scan's field of view cut flat
  /// (the brain-skull masks at the neck), the seam tree fails or the map folds (44 % there at
  /// radius 6, 1 % at 8).  Only failures that another radius can change are tried past (the
  /// seam tree, the cut, the Euler tour, an opening that removes the object, which ends the
  /// search); a bad option, a memory limit or a cancel from the callback is thrown at once.  If
  /// no radius meets the limit, the least folded is kept (its steps 1-3 run again, so that only
  /// one try is held at a time) with a warning; if none gives a seam tree, InputError names
  /// each radius's reason.
  bool search_open = false;
  std::vector<int> open_radii{0, 2, 4, 6, 8, 12, 16};
  double fold_limit = 0.05;
};

/// One radius tried by the search for a skeleton opening (PipelineOptions::search_open).
struct OpeningTry {
  int radius = 0;
  std::string failure;      ///< the error of steps 1-3 ("" where they succeeded)
  double outer_folded = 0;  ///< step 3's surface_fold where they succeeded
  std::size_t branches = 0;
  double seconds = 0;
};

struct PipelineResult {
  SkeletonResult skeleton;
  Cut cut;
  ParamVolume param;
  std::string skeleton_source = "outer";  ///< "outer" or the innermost layer's name
  double skeleton_outside_innermost = 0;  ///< fraction of skeleton voxels outside it
  std::vector<std::string> warnings;
  /// What is worth knowing but needs no action (the skeleton outside a shell layer).
  std::vector<std::string> notes;
  /// The opening radius step 1 used (the search's choice, or skeleton.open_radius), and the
  /// search's tries in order (empty without the search).
  int skeleton_open = 0;
  std::vector<OpeningTry> opening_tries;
  /// The chosen radius's steps; seconds_search: the search's other tries.
  double seconds_skeleton = 0, seconds_cut = 0, seconds_param = 0, seconds_search = 0;
};

/// Steps 1-5 on `outer`, a genus-0 mask (checked unless opt.check_genus0 is false), with the
/// layers of interest on its grid.  Progress stages, in order: "potential field", "critical
/// points", "pathlines", "skeleton tree" (step 1), "seam tree", "cut geometry", "cut lattice"
/// (step 2), "boundary uv" (step 3), "relax" (steps 4-5), "quality"; each ends at 1 (with
/// search_open, steps 1-3's stages are named "skeleton-open R: STAGE" for each radius R).  The
/// callback's calls never overlap (progress.h); throwing from it cancels.  Throws InputError
/// (MemoryLimitError for the memory limit) for input the pipeline cannot parametrize: another
/// topology, a layer that is not nested, a skeleton or cut that fails on this object.
PipelineResult parametrize_volume(const Mask& outer, const std::vector<LayerOfInterest>& layers,
                                  const PipelineOptions& opt = {}, const ProgressFn& progress = {});

/// What the run did, so that a warning suggests only what is left to try.
struct QualityContext {
  bool skeleton_from_layer = false;
  bool inner_is_shell = false;  ///< the innermost layer is a shell (no skeleton inside it)
  bool searched_open = false;   ///< --skeleton-open auto chose skeleton_open
  int skeleton_open = 0;
};

/// Warnings for quality figures far from what the shared scans and the phantoms give, saying
/// what they mean for the picture and what to try: over 8 % flipped voxels, a layer's uv
/// covering under half of the texture square.  parametrize_volume adds them to its warnings.
std::vector<std::string> quality_warnings(const ParamVolume& p, const QualityContext& c = {});

/// The report of NAME.uvw.json (everything but the caller's options): the layers' w, the seam
/// tree, the skeleton, the quality report and the seconds of each stage.
nlohmann::ordered_json pipeline_report(const PipelineResult& r);

/// The outer surface's voxels with their u, v (point data) as VTK polydata, for ParaView.
void write_surface_uv_vtp(const std::filesystem::path& path, const Mask& outer,
                          const ParamVolume& p);

}  // namespace strata
