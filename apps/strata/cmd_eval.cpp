// strata eval FILE NAME.uvw.nrrd --iso A [--iso B ...] -o REPORT_DIR: the evaluation of §5.2
// (Table 1, Figs. 17 and 18) as one report; see docs/eval.md.
#include <fstream>
#include <iostream>

#include "commands.h"
#include "strata/eval/baselines.h"
#include "strata/eval/evaluate.h"
#include "strata/param/param_io.h"
#include "strata/util/error.h"
#include "strata/util/progress.h"
#include "strata/util/version.h"
#include "strata/volume/io.h"
#include "strata/volume/resample.h"

namespace strata::cli {

namespace {

struct EvalArgs {
  std::string file, param, output;
  std::vector<std::string> isos;
  eval::EvalOptions opt;
  bool no_baselines = false, no_harmonic = false;
};

int run_eval(EvalArgs& a, const Globals& g) {
  for (const auto& t : a.isos) a.opt.surfaces.push_back(eval::parse_surface_spec(t));
  const std::filesystem::path out_dir = eval::check_report_dir(a.output);
  const Volume v = read_volume(a.file);
  Grid<float> scan = v.as_float();
  const render::UvwVolume uvw = render::read_uvw(a.param);
  // A parametrization of a coarsened copy (strata parametrize --downsample) is measured on its
  // own grid: the scan resampled onto it, which is the object the parametrization saw.
  bool coarser = uvw.geom.dims != scan.geom.dims;
  for (int k = 0; k < 3; ++k) coarser = coarser && uvw.geom.dims[k] <= scan.geom.dims[k];
  const bool resampled = coarser && same_box(scan.geom, uvw.geom);
  if (resampled)
    scan = resample_trilinear(scan, uvw.geom);
  else if (!scan.geom.same_grid(uvw.geom))
    throw InputError(a.param, "not on the grid of " + a.file +
                                  " nor on a coarser grid over its box (dims, spacing or origin "
                                  "differ)");
  a.opt.baselines = !a.no_baselines;
  a.opt.harmonic = !a.no_harmonic;
  ProgressBar bar(!g.quiet && ProgressBar::stderr_is_terminal());
  eval::EvalReport r;
  try {
    r = eval::evaluate(scan, uvw, a.opt, bar.callback());
  } catch (const InputError& e) {
    if (e.subject() != "uvw") throw;
    throw InputError(a.param, e.reason());  // the file it is about
  }
  bar.finish();
  // A surface without its baselines is a table with empty rows: say why where it is seen.
  for (const std::string& w : eval::baseline_warnings(r.json))
    std::cerr << "warning: " << w << "\n";
  nlohmann::ordered_json j;
  j["input"] = a.file;
  j["param"] = a.param;
  // How the report was made: what a reader needs to reproduce it (no date: apart from the
  // seconds of each part, the same input and options give the same report).
  j["made_by"] = {{"strata", version()}, {"cgal", eval::cgal_version()}};
  const std::filesystem::path sidecar = sidecar_path(a.param);
  if (std::ifstream in(sidecar); in) {
    const auto pj = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
    if (pj.is_object() && pj.contains("options"))
      j["param_options"] = pj["options"];
    else
      std::cerr << "warning: " << sidecar.string()
                << ": not a parametrization report (its options are not in the report)\n";
  }
  if (resampled) j["scan_resampled_to"] = dims_text(uvw.geom.dims);
  for (const auto& item : r.json.items()) j[item.key()] = item.value();
  r.json = std::move(j);
  eval::write_report(a.output, r);
  std::cout << eval::stretch_table_markdown(r.json);
  std::cout << (out_dir / "index.md").string() << " written\n";
  return 0;
}

}  // namespace

Run add_eval(CLI::App& app, const Globals& g) {
  auto a = std::make_shared<EvalArgs>();
  auto* sub = app.add_subcommand(
      "eval", "§5: stretch of Strata and CGAL's parametrizations (Table 1), Figs. 11, 13, 15-18");
  sub->add_option("FILE", a->file, "The scan")->required();
  sub->add_option("PARAM", a->param,
                  "Its parametrization: NAME.uvw.nrrd, or another tool's as a 3-component float "
                  "NRRD (u v w in [0, 1], NaN outside the object)")
      ->required();
  sub->add_option("--iso", a->isos,
                  "Surface to measure: V (the isosurface of value V) or V:R (sealed: the largest "
                  "component of value >= V closed by R voxels, cavities filled); repeatable")
      ->required();
  sub->add_option("-o,--output", a->output,
                  "Report folder (report.json, index.md, index.html, table1.csv)")
      ->required();
  sub->add_option("--step", a->opt.step, "Extract the isosurfaces every N voxels")
      ->check(CLI::Range(1, 16));
  sub->add_option("--tau", a->opt.tau, "uv jump that marks the seam (the seam-aware filter's)")
      ->check(CLI::Range(0.01, 1.0));
  sub->add_option("--bins", a->opt.bins, "w bins of the delta profile and the histogram")
      ->check(CLI::Range(1, 1000));
  sub->add_option("--phantom-size", a->opt.phantom_size,
                  "Size of the capped-cylinder reference of the delta profile (0: none)")
      ->check(CLI::Range(0, 256));
  sub->add_option("--pad", a->opt.pad,
                  "Grow the parametrization by N voxels (seam-aware) before reading uv back")
      ->check(CLI::Range(0, 8));
  sub->add_flag("--delta-relative", a->opt.delta_relative,
                "Fig. 18: each curve divided by its value at the surface (the scan in world "
                "units and the phantoms in voxels on one scale)");
  sub->add_flag("--meshes", a->opt.meshes,
                "Also write each measured surface as mesh_N.vtp (ParaView): every method's uv "
                "per vertex and L2 stretch per triangle");
  sub->add_flag("--no-baselines", a->no_baselines, "Skip CGAL's parametrizations");
  sub->add_flag("--no-harmonic", a->no_harmonic, "Skip the harmonic w of Fig. 17");
  return [a, &g] { return run_eval(*a, g); };
}

}  // namespace strata::cli
