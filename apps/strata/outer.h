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
/// With `defer_topology` the analysis and the check are left to apply_downsample: on a coarser
/// grid the pipeline needs that grid's topology, and the scan's would be an analysis for nothing.
OuterMask make_outer_mask(const Volume& v, const std::string& file, const OuterArgs& a,
                          const ProgressFn& progress, bool defer_topology = false);

/// "iso:1500@0.4" -> the layer of iso:1500 with w = 0.4; "iso:1500" -> w from d_f / d_o.
/// The region is cleaned as a nested genus-0 layer needs: closed by `close_radius` (bridges the
/// narrow openings of canals and pores), cavities filled, the largest component kept.
LayerOfInterest make_layer_of_interest(const Volume& v, const std::string& file,
                                       const std::string& text, int close_radius);

/// The outer mask and the layers' regions on the grid `factor` times coarser over the same box
/// (resample.h: a majority vote), cleaned again as before (the outer mask's --largest and
/// --fill-cavities; a layer's largest component, cavities filled), and the outer mask checked
/// to be genus 0 unless --any-topology (the error names `file`, the spec and the factor).
void downsample_inputs(OuterMask& outer, std::vector<LayerOfInterest>& layers, int factor,
                       const OuterArgs& a, const std::string& file);

/// Adds --downsample N|auto to `sub` (`text`: "1" by default).
void add_downsample_option(CLI::App* sub, std::string& text, const std::string& help);

/// --downsample's factor: N in [1, 16], or 0 for "auto".  InputError naming --downsample.
int parse_downsample(const std::string& text);

/// For --downsample auto: the smallest factor in [1, 16] whose coarse object's potential field
/// (the pipeline's largest allocation, potential_field_need) fits in `max_bytes` (0: the memory
/// available now).  `need` receives that estimate.  InputError naming `file` when even 16 does
/// not fit.
int auto_downsample(const Mask& outer, std::size_t max_bytes, const std::string& file,
                    std::size_t* need = nullptr);

/// After make_outer_mask(..., defer_topology = true) and make_layer_of_interest: resolves
/// `text` (parse_downsample, auto_downsample with `max_bytes`), moves outer and layers to the
/// coarse grid (downsample_inputs) or, at factor 1, checks the outer mask's topology on the
/// scan's grid.  Returns the factor; with `quiet` false an automatic choice is said on stderr
/// (ending `bar`'s line first).
int apply_downsample(OuterMask& outer, std::vector<LayerOfInterest>& layers,
                     const std::string& text, std::size_t max_bytes, const OuterArgs& a,
                     const std::string& file, ProgressBar& bar, bool quiet);

/// parametrize_volume, with a hint added to a memory limit's error: how --downsample lowers it
/// (`downsample`: the factor already in use).
PipelineResult parametrize_with_hint(const Mask& outer, const std::vector<LayerOfInterest>& layers,
                                     const PipelineOptions& opt, const ProgressFn& progress,
                                     int downsample);

}  // namespace strata::cli
