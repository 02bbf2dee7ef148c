#pragma once
// `strata eval`: the evaluation of §5.2 as one report.  For each isovalue, the isosurface of the
// scan with Strata's <u,v> read back at its vertices (readback.h), cut along the seam, Sander's
// stretch (stretch.h) of Strata and of CGAL's five parametrizations of the same cut surface
// (baselines.h): Table 1.  For the volume, the delta profile of Fig. 18 (against a capped
// cylinder phantom, natural and parametrized by the pipeline) and the w distribution against
// harmonic w of Fig. 17 (volume_metrics.h).
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "strata/eval/plot.h"
#include "strata/eval/stretch.h"
#include "strata/render/uvw.h"
#include "strata/util/progress.h"
#include "strata/volume/grid.h"

namespace strata::eval {

/// One surface of the table: the isosurface value = iso of the scan; with `close` >= 0 it is
/// sealed like the pipeline's masks: the region value >= iso closed by `close` voxels, its
/// cavities filled and only its largest component kept (classify.h clean_mask), and the scan
/// changed just enough that the isosurface bounds that region (see sealed_field).  -1: the raw
/// isosurface (all components, handles and cavities as the scan has them).
struct SurfaceSpec {
  float iso = 0;
  int close = -1;
};
/// "V" or "V:R" (R: the closing radius, sealed); InputError naming the text otherwise.
SurfaceSpec parse_surface_spec(const std::string& text);

/// The scan with every voxel of the sealed region at least iso + delta and every other voxel
/// below iso (delta: 1e-3 of the value range), so that the isosurface at iso is the sealed
/// region's boundary, at the scan's own subvoxel position wherever the scan agrees with it.
/// With `outer` (the parametrized object), the region is taken as the pipeline takes a layer of
/// interest: solid_layer_region(region, outer), everything inside it included (the brain inside
/// the skull), so that a shell gives its outer surface only.
Grid<float> sealed_field(const Grid<float>& scan, float iso, int close,
                         const Mask* outer = nullptr);

struct EvalOptions {
  std::vector<SurfaceSpec> surfaces;
  /// Isosurface resolution: the scan sampled every `step` voxels (Table 1's surfaces are a few
  /// 10^5 triangles; CGAL's solvers take seconds per 10^5).
  int step = 1;
  float tau = 0.25f;      ///< seam jump, as the renderer's seam-aware filter (RenderSettings)
  bool baselines = true;  ///< run CGAL's five parametrizations
  int bins = 20;          ///< w bins of the delta profile and the w histogram
  /// Size of the capped-cylinder phantom of the delta profile's reference (0: none).
  int phantom_size = 64;
  /// Fig. 18's plot: each curve divided by its own outermost bin's mean, so that the scan (per
  /// world unit) and the phantoms (per voxel) share one axis: "how many times the surface's
  /// distortion" at each depth.  report.json keeps the profiles as measured.
  bool delta_relative = false;
  bool harmonic = true;  ///< Fig. 17's harmonic w (a Laplace solve over the whole object)
  int pad = 2;           ///< layers of pad_uvw around the parametrized region for the read-back
  /// Fig. 13: torus phantoms (phantom_size) with these closures, parametrized by the pipeline.
  /// The phantom's tube is a third of its ring's radius, so its end caps meet, and the segment
  /// becomes a torus (genus 1, which the pipeline refuses), from closure 0.892 on at any size
  /// (0.88 closes on the voxels of a 32^3 phantom, not from 48^3 on).
  std::vector<double> torus_closures{0.25, 0.5, 0.75, 0.85, 0.88};
  int checker_size = 320;  ///< pixels of the Fig. 16 checkerboard renders (0: none)
  /// Fig. 11: the paper's skeleton settings (order m, divergence %), each on the capped cylinder
  /// (elongated) and the hand (branching) phantoms of phantom_size; empty: none.
  /// (6, 10) is not the paper's: at 10 % the hand loses a finger's branch (5 leaves, not 6, on
  /// the 48^3 and 64^3 phantoms; from 20-45 % on its tree is the same at m = 6), so that the
  /// figure shows the parameter acting.
  std::vector<std::pair<int, double>> sweep_settings{{6, 10}, {6, 45}, {6, 55}, {6, 60}, {10, 45}};
  /// Fig. 15: pixels of the ray-cast checkerboard render of each surface (the scan's isosurface
  /// through the renderer's checkerboard view of (u, v); 0: none).  Needs a GL context (EGL).
  int raycast_size = 320;
  /// Also each surface's measured disc as a VTK PolyData file (mesh_N.vtp in the report, N the
  /// surface's place in `surfaces`): world coordinates, per vertex each method's uv, per
  /// triangle each method's L2(T), to see in ParaView where a map stretches or flips.
  bool meshes = false;
};

/// One surface of the table: Sander stretch per method on the same triangles.
struct SurfaceEval {
  std::string name;  ///< "iso:600"
  std::map<std::string, Stretch> stretch;
  nlohmann::ordered_json info;  ///< mesh, seam, disc facts and per-method errors and seconds
  /// Fig. 16: checkerboard renders of the cut surface per method (uv scaled to its bounding box).
  std::map<std::string, render::Image> checker;
  /// With EvalOptions::meshes: the disc as a .vtp file's bytes (mesh_vtp): point arrays uv_M,
  /// cell arrays l2_M (NaN where flipped, as the stretch leaves them out) and flipped_M (1 or 0)
  /// per method M, and `filler` (1 on the fans that close the disc's holes, not measured).
  std::string vtp;
};

/// `uvw` as read_back_uv samples it (evaluate() pads it by opt.pad layers first, pad_uvw).
/// `outer`: the parametrized object (sealed surfaces are taken as layers of it, sealed_field).
SurfaceEval evaluate_surface(const Grid<float>& scan, const render::UvwVolume& uvw,
                             const SurfaceSpec& surface, const EvalOptions& opt,
                             const Mask* outer = nullptr);

/// The whole report: report.json's content and the images it refers to (file name -> image).
struct EvalReport {
  nlohmann::ordered_json json;
  std::map<std::string, render::Image> images;
  std::map<std::string, std::string> files;  ///< other files of the report: name -> bytes
};

/// Throws InputError when the scan and the parametrization are not on the same grid.
EvalReport evaluate(const Grid<float>& scan, const render::UvwVolume& uvw, const EvalOptions& opt,
                    const ProgressFn& progress = {});

/// The stretch table of Table 1 (methods x surfaces) as Markdown: raw L2 (Table 1's numbers),
/// normalised L2 and Linf, flipped triangles.
std::string stretch_table_markdown(const nlohmann::ordered_json& report);
/// The same figures as CSV, one row per surface and method (REPORT_DIR/table1.csv), every
/// stretch figure with 9 significant digits.
std::string stretch_table_csv(const nlohmann::ordered_json& report);

/// One line per surface whose CGAL baselines are missing from the table, and why (the cut
/// surface is no disc, or a method failed): the table's empty rows explained where it is printed.
std::vector<std::string> baseline_warnings(const nlohmann::ordered_json& report);

/// REPORT_DIR/report.json, index.md, index.html and the PNGs, written into a temporary folder
/// beside `dir` and renamed into place, so a failure leaves no partial report.  An existing `dir`
/// is replaced only when it is empty or holds a previous report (report.json); otherwise
/// InputError.
void write_report(const std::filesystem::path& dir, const EvalReport& r);
/// write_report's checks on `dir`, for callers to fail before the work; returns the folder's
/// normalised name.
std::filesystem::path check_report_dir(const std::filesystem::path& dir);

}  // namespace strata::eval
