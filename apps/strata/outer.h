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
  bool offers_any_topology = false;  ///< the command has --any-topology (its errors say so)
};

/// Adds --outer, --largest, --fill-cavities, --open, --close to `sub`, and --any-topology where
/// `any_topology` (classify, skeleton: what needs no genus 0); --outer is required unless
/// `outer_required` is false (strata demo: only with --scan).  The spec's syntax is checked as
/// the options are parsed, before any scan is read.
void add_outer_options(CLI::App* sub, OuterArgs& a, bool outer_required = true,
                       bool any_topology = false);

/// A validator for --layer: SPEC or SPEC@W, its syntax (as make_layer_of_interest reads it).
CLI::Validator layer_spec_check();

/// What --downsample asks of make_outer_mask.
struct DownsampleRequest {
  std::string text = "1";      ///< N, or auto
  std::size_t max_bytes = 0;   ///< auto's budget for the potential field; 0: the memory available
  bool use_fft = true;         ///< the field's method (its memory estimate)
  bool quiet = true;           ///< false: auto says its choice on stderr
  ProgressBar* bar = nullptr;  ///< its line is ended before that
};

struct OuterMask {
  Mask mask;
  Topology topology;   ///< of `mask`; with downsample > 1 filled in by downsample_inputs
  int downsample = 1;  ///< the factor --downsample resolved to
  Mask coarse_vote;    ///< auto's majority vote at that factor (downsample_inputs reuses it)
  /// With downsample > 1 (and no --any-topology): the classified mask before cleaning, for the
  /// hint of the coarse grid's genus check (the --close that seals its handles); then dropped.
  Mask raw;
};

/// Classifies `v` (read from `file`) by the spec and cleans the mask.  At --downsample 1 it
/// checks that the object is genus 0 unless --any-topology was given (InputError with what was
/// found and what to try); with a larger factor that check is downsample_inputs' (the pipeline
/// needs the coarse grid's topology, and the scan's would be an analysis for nothing).  `auto`
/// is resolved here, before the layers' work (auto_downsample).
OuterMask make_outer_mask(const Volume& v, const std::string& file, const OuterArgs& a,
                          const ProgressFn& progress, const DownsampleRequest& ds = {});

/// "iso:1500@0.4" -> the layer of iso:1500 with w = 0.4; "iso:1500" -> w from d_f / d_o.
/// The region is cleaned as a nested genus-0 layer needs: closed by `close_radius` (bridges the
/// narrow openings of canals and pores), cavities filled, the largest component kept.
LayerOfInterest make_layer_of_interest(const Volume& v, const std::string& file,
                                       const std::string& text, int close_radius);

/// With outer.downsample > 1: the outer mask and the layers' regions on the grid that many
/// times coarser over the same box (resample.h: a majority vote), cleaned again as before (the
/// outer mask's --largest and --fill-cavities; a layer's largest component, cavities filled),
/// and the outer mask checked to be genus 0 unless --any-topology (the error names `file`, the
/// spec and the factor).  Nothing at factor 1.
void downsample_inputs(OuterMask& outer, std::vector<LayerOfInterest>& layers, const OuterArgs& a,
                       const std::string& file, const ProgressFn& progress = {});

/// Adds --downsample N|auto to `sub` (`text`: "1" by default).
void add_downsample_option(CLI::App* sub, std::string& text, const std::string& help);

/// --downsample's factor: N (digits only) in [1, 16], or 0 for "auto".  InputError naming
/// --downsample.
int parse_downsample(const std::string& text);

struct AutoDownsample {
  int factor = 1;
  std::size_t need = 0;   ///< the field's estimate at that factor
  std::size_t limit = 0;  ///< the budget it was held to
  Mask vote;              ///< the majority vote at that factor (empty at 1)
};

/// For --downsample auto: the smallest factor in [1, 16] whose coarse object's potential field
/// (the pipeline's largest allocation, potential_field_need) fits in `max_bytes` (0: the memory
/// available now).  The estimate is of the whole outer mask, an upper bound where step 1 runs
/// on less of it (--skeleton-open, --skeleton-from-layer).  InputError naming `file` when even
/// 16 does not fit.
AutoDownsample auto_downsample(const Mask& outer, std::size_t max_bytes, bool use_fft,
                               const std::string& file, const ProgressFn& progress = {});

/// parametrize_volume, with a hint added to a memory limit's error: how --downsample lowers it
/// (`downsample`: the factor already in use).
PipelineResult parametrize_with_hint(const Mask& outer, const std::vector<LayerOfInterest>& layers,
                                     const PipelineOptions& opt, const ProgressFn& progress,
                                     int downsample);

/// A scan as the renderer sees it in the demo and in a starter scene (parametrize --scene): the
/// cleaned outer mask at 1000 and the layers' regions at 2000, 3000 ..., smoothed by one 3^3
/// box pass (shading without voxel steps).
Grid<float> mask_volume(const Mask& outer, const std::vector<LayerOfInterest>& layers);

/// Adds --skeleton-open R|auto to `sub` (`text`: "auto" by default); apply_skeleton_open sets
/// the pipeline's options from it (auto: PipelineOptions::search_open from radius 0).
void add_skeleton_open_option(CLI::App* sub, std::string& text, const std::string& what);
void apply_skeleton_open(const std::string& text, PipelineOptions& opt);
/// --skeleton-open's radius: digits in [0, 64], or -1 for "auto".  InputError naming the option.
int parse_skeleton_open(const std::string& text);

/// Adds --seam-side L|R|A|P|S|I to `sub` (`letter`: empty by default, no preference).
void add_seam_side_option(CLI::App* sub, std::string& letter);

/// --seam-side's letter as a direction along the index axes of grid `g` (SeamOptions::side,
/// physical units): the patient's left, right, anterior, posterior, superior or inferior (LPS:
/// +x left, +y posterior, +z superior) through g's direction; on a grid that names no patient
/// axes the stored axes are taken for LPS.  Zero for an empty letter.
Vec3 seam_side_direction(const std::string& letter, const Geometry& g);

}  // namespace strata::cli
