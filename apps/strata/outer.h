#pragma once
// The outer-mask options shared by every subcommand that takes --outer SPEC (classify now;
// skeleton, cut and parametrize later): the same flags, the same meaning, the same checks.
#include <CLI/CLI.hpp>
#include <string>

#include "strata/param/parametrize.h"
#include "strata/param/pipeline.h"
#include "strata/util/progress.h"
#include "strata/volume/classify.h"
#include "strata/volume/grid.h"
#include "strata/volume/topology.h"

namespace strata::cli {

struct OuterArgs {
  std::string spec;
  MaskOptions clean;
  bool any_topology = false;
};

/// Adds --outer, --largest, --fill-cavities, --open, --close and --any-topology to `sub`;
/// --outer is required unless `outer_required` is false (strata demo: only with --scan).
void add_outer_options(CLI::App* sub, OuterArgs& a, bool outer_required = true);

struct OuterMask {
  Mask mask;
  Topology topology;
};

/// Classifies `v` (read from `file`) by the spec, cleans the mask, and checks that the object is
/// genus 0 unless --any-topology was given (InputError with what was found and what to try).
OuterMask make_outer_mask(const Volume& v, const std::string& file, const OuterArgs& a,
                          const ProgressFn& progress);

/// "iso:1500@0.4" -> the layer of iso:1500 with w = 0.4; "iso:1500" -> w from d_f / d_o.
/// The region is cleaned as a nested genus-0 layer needs: closed by `close_radius` (bridges the
/// narrow openings of canals and pores), cavities filled, the largest component kept.
LayerOfInterest make_layer_of_interest(const Volume& v, const std::string& file,
                                       const std::string& text, int close_radius);

/// The outer mask and the layers' regions on the grid `factor` times coarser over the same box
/// (resample.h: a majority vote), cleaned again as before (the outer mask's --largest and
/// --fill-cavities; a layer's largest component, cavities filled), and the outer mask checked
/// to be genus 0 unless --any-topology (`what` names it in the error).
void downsample_inputs(OuterMask& outer, std::vector<LayerOfInterest>& layers, int factor,
                       const OuterArgs& a, const std::string& what);

/// parametrize_volume, with a hint added to a memory limit's error: how --downsample lowers it
/// (`downsample`: the factor already in use).
PipelineResult parametrize_with_hint(const Mask& outer, const std::vector<LayerOfInterest>& layers,
                                     const PipelineOptions& opt, const ProgressFn& progress,
                                     int downsample);

}  // namespace strata::cli
