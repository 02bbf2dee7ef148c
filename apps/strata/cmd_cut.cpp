// strata cut FILE --outer SPEC -o DIR: step 2 of the paper, the seam tree (.vtp), the cut
// geometry (.ply) and a JSON summary of the cut spring lattice, for ParaView and for checking.
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "outer.h"
#include "strata/cut/volumetric_cut.h"
#include "strata/skeleton/curve_skeleton.h"
#include "strata/util/atomic_file.h"
#include "strata/util/error.h"
#include "strata/volume/io.h"

namespace strata::cli {

namespace {

struct CutArgs {
  std::string file, output;
  OuterArgs outer;
  SkeletonOptions skeleton;
  CutOptions cut;
  std::string seam_side;  ///< --seam-side
  bool json = false;
};

int run_cut(const CutArgs& a, const Globals& g) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (fs::exists(a.output, ec) && !fs::is_directory(a.output, ec))
    throw InputError(a.output, "exists and is not a directory");
  ProgressBar bar(!g.quiet && ProgressBar::stderr_is_terminal());
  check_writable_folder(a.output);  // before the work
  const Volume v = read_volume(a.file);
  const OuterMask om = make_outer_mask(v, a.file, a.outer, bar.callback());
  const SkeletonResult s = curve_skeleton(om.mask, a.skeleton, bar.callback());
  CutOptions cut = a.cut;
  cut.seam.side = seam_side_direction(a.seam_side, om.mask.geom);
  const Cut c = volumetric_cut(om.mask, s.tree, cut, bar.callback());
  bar.finish();
  fs::create_directories(a.output, ec);
  if (ec) throw InputError(a.output, "cannot create the output folder: " + ec.message());
  const fs::path dir(a.output);
  write_skeleton_vtp(dir / "skeleton_tree.vtp", s.tree);
  write_seam_vtp(dir / "seam_tree.vtp", c.seam, om.mask.geom);
  write_cut_ply(dir / "cut_geometry.ply", c.geometry);
  nlohmann::ordered_json j{{"seam_nodes", c.seam.nodes.size()},
                           {"seam_length", c.seam.length},
                           {"triangles", c.geometry.triangles.size()},
                           {"springs_total", c.lattice.springs_total},
                           {"springs_cut", c.lattice.springs_cut},
                           {"springs_restored", c.springs_restored},
                           {"isomorphic", c.isomorphic},
                           {"masses", c.lattice.masses.size()},
                           {"skeleton",
                            {{"nodes", s.tree.nodes.size()},
                             {"leaves", s.tree.leaves()},
                             {"forks", s.tree.forks()},
                             {"segments", s.tree.branches.size()}}},
                           {"seconds",
                            {{"skeleton", s.seconds()},
                             {"seam_tree", c.seconds_seam},
                             {"cut_geometry", c.seconds_geometry},
                             {"cut_lattice", c.seconds_lattice}}},
                           {"files", {"skeleton_tree.vtp", "seam_tree.vtp", "cut_geometry.ply"}}};
  write_text_atomically(dir / "cut.json", j.dump(2) + "\n");
  if (a.json)
    std::cout << j.dump(2) << "\n";
  else
    std::cout << a.output << ": seam tree of " << c.seam.nodes.size() << " nodes (" << c.seam.length
              << " voxels long), " << c.geometry.triangles.size() << " cut triangles, "
              << c.lattice.springs_cut << " of " << c.lattice.springs_total << " springs cut\n";
  return 0;
}

}  // namespace

Run add_cut(CLI::App& app, const Globals& g) {
  auto a = std::make_shared<CutArgs>();
  auto* sub = app.add_subcommand(
      "cut", "Step 2: seam tree, cut geometry and the cut spring lattice of the outer object");
  sub->add_option("FILE", a->file, "Volume")->required();
  sub->add_option("-o,--output", a->output,
                  "Output folder: skeleton_tree.vtp, seam_tree.vtp, cut_geometry.ply, cut.json")
      ->required();
  add_outer_options(sub, a->outer);
  add_seam_side_option(sub, a->seam_side);
  sub->add_option("--order", a->skeleton.order, "Potential field order m (1..10)")
      ->check(CLI::Range(1, 10));
  sub->add_option("--divergence", a->skeleton.divergence_percent,
                  "Percentage of low-divergence seeds for level 1")
      ->check(CLI::Range(0.0, 100.0));
  sub->add_option("--curvature-weight", a->cut.seam.curvature_weight,
                  "Seam penalty for flat surface voxels")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--visibility-weight", a->cut.seam.visibility_weight,
                  "Seam penalty for exposed surface voxels")
      ->check(CLI::NonNegativeNumber);
  sub->add_option(
         "--skeleton-open", a->skeleton.open_radius,
         "Compute the skeleton of the outer mask opened by this radius (voxels): no branches "
         "into thin appendages or surface noise; the tree stays inside the mask")
      ->check(CLI::Range(0, 64));
  sub->add_flag("--json", a->json, "Print the JSON summary");
  return [a, &g] { return run_cut(*a, g); };
}

}  // namespace strata::cli
