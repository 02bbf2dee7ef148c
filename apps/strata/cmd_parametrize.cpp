// strata parametrize FILE --outer SPEC [--layer SPEC[@W] ...] -o NAME.uvw.nrrd: steps 1-5 of the
// paper, the <u, v, w> of every object voxel (NAME.uvw.nrrd) and the report (NAME.uvw.json).
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>

#include "commands.h"
#include "outer.h"
#include "strata/param/param_io.h"
#include "strata/param/pipeline.h"
#include "strata/render/starter_scene.h"
#include "strata/skeleton/skeleton_tree.h"
#include "strata/util/atomic_file.h"
#include "strata/util/error.h"
#include "strata/volume/io.h"
#include "strata/volume/morphology.h"

namespace strata::cli {

namespace {

struct ParamArgs {
  std::string file, output, keep_stages, scene;
  OuterArgs outer;
  std::vector<std::string> layers;
  PipelineOptions opt;
  std::string seam_side;  ///< --seam-side: empty, or L R A P S I
  std::string springs = "hooke", solver = "pcg";
  bool no_adapt = false, json = false;
  int layer_close = 0;
  std::string downsample = "1";        // N or auto (parse_downsample)
  std::string skeleton_open = "auto";  // R or auto (PipelineOptions::search_open)
  double max_memory_mib = 0;
};

/// The starter scene's camera on the object (framing_camera of the mask's voxels' box).
render::Camera starter_camera(const Mask& m, bool anatomical) {
  const VoxelBox b = voxel_box(m);
  if (b.empty()) return {};  // no object: the pipeline refuses it before the scene is written
  return render::framing_camera(render::display_box(m.geom, b.lo, b.hi), anatomical);
}

int run_parametrize(ParamArgs& a, const Globals& g) {
  const auto started = std::chrono::steady_clock::now();
  namespace fs = std::filesystem;
  if (a.springs == "cubic") a.opt.param.relax.law = SpringLaw::cubic;
  if (a.solver == "gauss-seidel") a.opt.param.relax.solver = RelaxSolver::gauss_seidel;
  a.opt.param.adapt_w = !a.no_adapt;
  a.opt.param.relax.threads = a.opt.skeleton.threads;  // one --threads for every stage
  a.opt.param.boundary.threads = a.opt.skeleton.threads;
  a.opt.skeleton.max_bytes = static_cast<std::size_t>(a.max_memory_mib * 1024.0 * 1024.0);
  apply_skeleton_open(a.skeleton_open, a.opt);
  std::error_code ec;
  // The starter scene's object volume: the scan blanked outside the object when every spec is
  // an isovalue above the outer one, else (masks, labels, ranges) the cleaned masks, as strata
  // demo --scan shows.
  std::optional<std::vector<double>> scene_thresholds;
  if (!a.scene.empty()) try {
      scene_thresholds = render::iso_thresholds(a.outer.spec, a.layers);
    } catch (const InputError&) {  // a bad spec: make_outer_mask says so, naming the file
    }
  const bool scene_iso = scene_thresholds.has_value();
  const fs::path scene_volume_path =
      a.scene.empty()
          ? fs::path()
          : fs::path(a.scene).replace_extension(scene_iso ? ".scan.nrrd" : ".masks.nrrd");
  if (!a.scene.empty()) {  // before the work: a scene that cannot be written loses nothing
    const fs::path dir = fs::absolute(a.scene, ec).parent_path();
    if (!fs::is_directory(dir, ec))
      throw InputError(a.scene, "its folder " + dir.string() + " does not exist");
    if (fs::is_directory(a.scene, ec)) throw InputError(a.scene, "is a folder");
    // Five files, five names: the scene must not overwrite the scan, the uvw or its report.
    auto same = [](const fs::path& x, const fs::path& y) {
      std::error_code ex, ey;
      const fs::path cx = fs::weakly_canonical(fs::absolute(x, ex), ex);
      const fs::path cy = fs::weakly_canonical(fs::absolute(y, ey), ey);
      return !ex && !ey && cx == cy;
    };
    const fs::path others[] = {a.file, a.output, sidecar_path(a.output)};
    for (const fs::path& mine : {fs::path(a.scene), scene_volume_path})
      for (const fs::path& other : others)
        if (same(mine, other))
          throw InputError(a.scene, "its " + std::string(mine == a.scene ? "" : "volume ") +
                                        mine.string() + " would overwrite " + other.string());
    check_writable(a.scene);
    check_writable(scene_volume_path);
  }
  // Every output before the work (minutes on a clinical CT): a name that cannot be written
  // fails at once, and nothing is written when one of them would fail at the end.
  // NAME.uvw.nrrd, so that its report, NAME.uvw.json, cannot be a scene or another file of the
  // user's (head.nrrd's report would have replaced a scene head.json).
  std::string name = fs::path(a.output).filename().string();
  for (char& c : name) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (name.size() <= 9 || name.compare(name.size() - 9, 9, ".uvw.nrrd") != 0)
    throw InputError(a.output,
                     "name the parametrization NAME.uvw.nrrd (a NRRD volume; its report "
                     "goes beside it as NAME.uvw.json)");
  check_writable(a.output);
  check_writable(sidecar_path(a.output));
  if (!a.keep_stages.empty()) check_writable_folder(a.keep_stages);
  ProgressBar bar(!g.quiet && ProgressBar::stderr_is_terminal());
  Volume v = read_volume(a.file);  // not const: the starter scene blanks it at the end
  // With --downsample the object is classified and cleaned at the scan's resolution, then
  // parametrized on the coarse grid, whose topology is what the pipeline needs.
  OuterMask om = make_outer_mask(v, a.file, a.outer, bar.callback(),
                                 {.text = a.downsample,
                                  .max_bytes = a.opt.skeleton.max_bytes,
                                  .use_fft = a.opt.skeleton.use_fft,
                                  .quiet = g.quiet,
                                  .bar = &bar});
  std::vector<LayerOfInterest> layers;
  for (const auto& t : a.layers)
    layers.push_back(make_layer_of_interest(v, a.file, t, a.layer_close));
  // What the starter scene needs of the scan's resolution, before downsample_inputs replaces
  // the masks by the coarse ones: the object grown by 2 voxels (its surface's partial voxels
  // stay; a uint8 mask, the scan itself is blanked in place at the end), or the masks.
  Mask scene_keep;
  std::vector<LayerOfInterest> scene_layers;
  Mask scene_outer;
  if (!a.scene.empty() && scene_iso)
    scene_keep = dilate(om.mask, 2);
  else if (!a.scene.empty()) {
    scene_outer = om.mask;
    scene_layers = layers;
  }
  render::StarterScene scene;
  if (!a.scene.empty()) {
    scene.camera = starter_camera(om.mask, v.geom().anatomical);
  }
  downsample_inputs(om, layers, a.outer, a.file, bar.callback());
  a.opt.cut.seam.side = seam_side_direction(a.seam_side, om.mask.geom);
  const PipelineResult r =
      parametrize_with_hint(om.mask, layers, a.opt, bar.callback(), om.downsample);
  bar.finish();
  for (const auto& w : r.notes) std::cerr << "note: " << w << "\n";
  for (const auto& w : r.warnings) std::cerr << "warning: " << w << "\n";

  // The scene's volume first (the largest file: if it cannot be written, nothing else is), the
  // scene itself last, when everything it refers to exists.
  if (!a.scene.empty()) {
    // The outermost layer of interest: its w, and the outer shell's thickness above it, the
    // mean skeleton distance of the outer surface less the layer's (voxels of the scan).
    double layer_w = 0, layer_d = -1;
    for (const auto& l : r.param.layers)
      if (l.w < 1 && l.d_f > layer_d) {
        layer_w = l.w;
        layer_d = l.d_f;
      }
    scene.checker_w0 = render::starter_checker_w0(layer_w);
    if (layer_d >= 0)
      scene.outer_alpha =
          render::starter_haze_alpha((r.param.d_o - layer_d) * double(om.downsample));
    scene.scene = a.scene;
    scene.volume = scene_volume_path;
    scene.uvw = a.output;
    if (scene_iso) {
      scene.thresholds = *scene_thresholds;
      std::visit(
          [&](auto& grid) {
            if (grid.data.empty()) return;
            const auto [lo, hi] = std::minmax_element(grid.data.begin(), grid.data.end());
            scene.ramp = render::starter_ramp(scene.thresholds, double(*lo), double(*hi));
            const auto blank = *lo;
            for (std::size_t i = 0; i < grid.data.size(); ++i)
              if (!scene_keep.data[i]) grid.data[i] = blank;
          },
          v.grid);
      write_volume(scene.volume, v);
    } else {
      for (std::size_t i = 0; i <= scene_layers.size(); ++i)
        scene.thresholds.push_back(500.0 + 1000.0 * double(i));
      scene.ramp = 100;
      write_volume(scene.volume, mask_volume(scene_outer, scene_layers));
    }
  }
  write_param(a.output, r.param);
  nlohmann::ordered_json j;
  j["input"] = a.file;
  j["output"] = fs::path(a.output).filename().string();
  // Every option that shapes the result, so that the run can be rebuilt from its outputs (and
  // strata eval's --iso V:R can take the sealing radius the outer mask had).
  j["options"] = {{"outer", a.outer.spec},
                  {"largest", a.outer.clean.largest},
                  {"fill_cavities", a.outer.clean.fill_cavities},
                  {"close", a.outer.clean.close_radius},
                  {"open", a.outer.clean.open_radius},
                  {"layer_close", a.layer_close},
                  {"seam_side", a.seam_side},
                  {"downsample", om.downsample},
                  {"downsample_auto", a.downsample == "auto"},
                  {"layers", a.layers},
                  {"springs", a.springs},
                  {"solver", a.solver},
                  {"w_adaption", a.no_adapt ? "none" : "sqrt"},
                  {"w_stiffness_exponent", a.opt.param.w_stiffness_exponent},
                  {"stretch_rounds", a.opt.param.boundary.stretch_rounds},
                  {"separate_sides", a.opt.param.boundary.separate_sides},
                  {"hold_cut_uv", a.opt.param.hold_cut_uv},
                  {"order", a.opt.skeleton.order},
                  {"divergence_percent", a.opt.skeleton.divergence_percent},
                  {"skeleton_open", r.skeleton_open},
                  {"skeleton_open_auto", a.opt.search_open},
                  {"skeleton_from_layer", a.opt.skeleton_from_layer},
                  {"tolerance", a.opt.param.relax.tolerance}};
  const nlohmann::ordered_json report = pipeline_report(r);
  for (const auto& item : report.items()) j[item.key()] = item.value();
  write_text_atomically(sidecar_path(a.output), j.dump(2) + "\n");
  if (!a.scene.empty())
    write_text_atomically(a.scene, render::starter_scene_json(scene).dump(2) + "\n");
  if (!a.keep_stages.empty()) {
    fs::create_directories(a.keep_stages, ec);
    if (ec) throw InputError(a.keep_stages, "cannot create the folder: " + ec.message());
    const fs::path dir(a.keep_stages);
    write_skeleton_vtp(dir / "skeleton_tree.vtp", r.skeleton.tree);
    write_seam_vtp(dir / "seam_tree.vtp", r.cut.seam, om.mask.geom);
    write_cut_ply(dir / "cut_geometry.ply", r.cut.geometry);
    write_surface_uv_vtp(dir / "surface_uv.vtp", om.mask, r.param);
    // Where the map folds: the flipped fraction's voxels (2) among those it measured (1), on the
    // parametrization's grid, for a viewer's label overlay (3D Slicer, ParaView).
    Mask flipped;
    flipped.geom = r.param.geom;
    flipped.data = r.param.jacobian;
    write_volume(dir / "flipped.nrrd", flipped);
  }
  if (a.json) {
    std::cout << j.dump(2) << "\n";
    return 0;
  }
  const auto& q = r.param.quality;
  std::cout << a.output << ": " << r.cut.lattice.masses.size() << " voxels parametrized in "
            << j["seconds"]["total"].get<double>() << " s";
  if (om.downsample > 1)
    std::cout << " on a " << dims_text(om.mask.dims()) << " grid (the scan's "
              << dims_text(v.geom().dims) << " / " << om.downsample << ")";
  // The pipeline's seconds are steps 1-5; reading, classifying and writing come on top.
  std::printf(" (%.1f s in all, with reading, classifying and writing)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count());
  // The search's tries, one line each: why a smaller opening was not kept.
  if (!r.opening_tries.empty()) {
    std::cout << "  skeleton: --skeleton-open " << r.skeleton_open;
    if (om.downsample > 1 && r.skeleton_open > 0)  // the radius is in the coarse grid's voxels
      std::cout << " (coarse voxels: " << r.skeleton_open * om.downsample << " of the scan's)";
    std::cout << ", chosen by auto:\n";
    for (const OpeningTry& t : r.opening_tries) {
      char buf[96];
      if (t.failure.empty())
        std::snprintf(buf, sizeof buf, "%s, outer surface folded %.1f %%",
                      t.branches == 0   ? "one node"
                      : t.branches == 1 ? "1 branch"
                                        : (std::to_string(t.branches) + " branches").c_str(),
                      100 * t.outer_folded);
      std::cout << "    radius " << t.radius << ": " << (t.failure.empty() ? buf : t.failure)
                << "\n";
    }
  }
  for (const auto& l : j["layers"])
    std::printf("  layer %s: w = %.3g, uv coverage %.2g, flipped %.1f %% within 2 voxels of it\n",
                l["name"].get<std::string>().c_str(), l["w"].get<double>(),
                l["uv_coverage"].get<double>(), 100 * l["flipped_near"].get<double>());
  // Percentages, as the search's lines and the warnings give them (the report keeps fractions).
  std::printf(
      "  quality: relative residual %.3g, flipped %.1f %% of %zu voxels (%.1f %% of the %zu "
      "within 2 voxels of the surfaces), outer surface folded %.1f %%, w monotone %.1f %%\n",
      q.relative_residual, 100 * q.flipped_fraction, q.jacobian_voxels,
      100 * q.flipped_near_surfaces, q.near_surface_voxels, 100 * q.outer_folded,
      100 * q.w_monotone_fraction);
  if (!a.scene.empty()) {
    std::cout << "  scene: " << a.scene << " (the object's volume in " << scene.volume.string()
              << "): strata render " << a.scene << " -o picture.png, or strata view " << a.scene
              << "\n";
    // The camera faces the patient only where the file says where the patient is (headsq's
    // stored axes put its head upside down).
    if (!v.geom().anatomical)
      std::cout << "  " << a.file
                << " does not say where the patient is: the scene shows its axes as stored "
                   "(the third one up); if the picture is upside down or mirrored, add "
                   "\"orientation\" to the scene (e.g. \"LPI\": where the file's +x, +y, +z "
                   "point; docs/render.md)\n";
  }
  return 0;
}

}  // namespace

Run add_parametrize(CLI::App& app, const Globals& g) {
  auto a = std::make_shared<ParamArgs>();
  auto* sub = app.add_subcommand(
      "parametrize", "Steps 1-5: the <u,v,w> parametrization volume of the outer object");
  sub->add_option("FILE", a->file, "Volume")->required();
  sub->add_option("-o,--output", a->output, "NAME.uvw.nrrd (the report goes to NAME.uvw.json)")
      ->required();
  add_outer_options(sub, a->outer);
  sub->add_option(
         "--layer", a->layers,
         "Layer of interest: iso:V, range:A:B, label:N, label:N:FILE or mask:FILE, optionally "
         "@W to "
         "give its w (else d_f / d_o); repeatable")
      ->check(layer_spec_check());
  sub->add_option("--layer-close", a->layer_close,
                  "Close the layers' regions by this radius (voxels) before filling their "
                  "cavities: a layer of interest must be a closed genus-0 surface")
      ->check(CLI::Range(0, 64));
  add_downsample_option(sub, a->downsample,
                        "Parametrize on a grid N times coarser over the same box (a clinical CT); "
                        "the renderer textures the full scan with it.  auto: the smallest N whose "
                        "potential field fits in --max-memory (else the memory available)");
  sub->add_option("--max-memory", a->max_memory_mib,
                  "Refuse (exit 2) if the potential field needs more than this many MiB (default: "
                  "the memory available)")
      ->check(CLI::Range(0.0, 1e9));
  sub->add_option("--scene", a->scene,
                  "Also write a scene for strata render / view of the result (NAME.json) and the "
                  "object's volume beside it: the scan outside the object blanked (NAME.scan.nrrd) "
                  "or, for mask, label or range specs (or layers not above the outer isovalue), "
                  "the cleaned masks (NAME.masks.nrrd)");
  sub->add_option(
      "--keep-stages", a->keep_stages,
      "Folder for skeleton_tree.vtp, seam_tree.vtp, cut_geometry.ply, surface_uv.vtp and "
      "flipped.nrrd (per voxel: 0 not measured, 1 right, 2 the uvw frame flipped)");
  sub->add_option("--springs", a->springs, "Spring law of the <u,v> relaxation")
      ->check(CLI::IsMember({"hooke", "cubic"}));
  sub->add_option("--solver", a->solver, "pcg, or the plain gauss-seidel reference")
      ->check(CLI::IsMember({"pcg", "gauss-seidel"}));
  sub->add_option("--tolerance", a->opt.param.relax.tolerance, "Relative residual of the solves")
      ->check(CLI::Range(1e-14, 1e-2));
  sub->add_flag("--no-w-adaption", a->no_adapt, "Skip step 5 (w = sqrt(w))");
  sub->add_option("--w-stiffness", a->opt.param.w_stiffness_exponent,
                  "alpha: w springs of stiffness 1/d^alpha (d: skeleton distance); 0: uniform")
      ->check(CLI::Range(0.0, 4.0));
  sub->add_option("--stretch-rounds", a->opt.param.boundary.stretch_rounds,
                  "Rounds of stretch-minimizing reweighting of the outer surface's <u,v> "
                  "(0: the uniform-weight map)")
      ->check(CLI::Range(0, 20));
  sub->add_flag("--separate-sides,!--no-separate-sides", a->opt.param.boundary.separate_sides,
                "Step 3: no surface-graph edges between the two sides of structures a few "
                "voxels thin (default on)");
  sub->add_flag("--hold-cut-uv", a->opt.param.hold_cut_uv,
                "Step 4: hold the voxels next to the cut at their seam side's uv (the paper's "
                "reading; by default the springs across the cut keep the seam's jump, which "
                "leaves no band of still u beside the seam)");
  add_seam_side_option(sub, a->seam_side);
  sub->add_flag("--skeleton-from-layer", a->opt.skeleton_from_layer,
                "Compute the skeleton from the innermost layer of interest (paper §5.1)");
  sub->add_option("--order", a->opt.skeleton.order, "Potential field order m (1..10)")
      ->check(CLI::Range(1, 10));
  sub->add_option("--divergence", a->opt.skeleton.divergence_percent,
                  "Percentage of low-divergence seeds for level 1")
      ->check(CLI::Range(0.0, 100.0));
  add_skeleton_open_option(sub, a->skeleton_open,
                           "the outer mask (the innermost layer with --skeleton-from-layer)");
  sub->add_option("--threads", a->opt.skeleton.threads, "Threads (0: all cores); same output")
      ->check(CLI::Range(0, 256));
  sub->add_flag("--json", a->json, "Print the report as JSON");
  return [a, &g] { return run_parametrize(*a, g); };
}

}  // namespace strata::cli
