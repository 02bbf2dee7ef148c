// strata skeleton FILE --outer SPEC -o skel.vtp: step 1 of the paper, the potential-field
// curve-skeleton of the outer object merged into one skeleton tree (VTK polydata for ParaView).
#include <cctype>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>

#include "commands.h"
#include "outer.h"
#include "strata/skeleton/curve_skeleton.h"
#include "strata/util/atomic_file.h"
#include "strata/volume/io.h"

namespace strata::cli {

namespace {

struct SkeletonArgs {
  std::string file, output;
  OuterArgs outer;
  SkeletonOptions opt;
  bool direct = false;
  bool json = false;
  double max_memory_mib = 0;
};

nlohmann::ordered_json summary(const SkeletonResult& r) {
  return {{"nodes", r.tree.nodes.size()},
          {"leaves", r.tree.leaves()},
          {"forks", r.tree.forks()},
          {"segments", r.tree.branches.size()},
          {"is_tree", r.tree.is_tree()},
          {"critical_points", {{"sinks", r.sinks}, {"saddles", r.saddles}, {"sources", r.sources}}},
          {"pathlines", {{"level0", r.level0_segments}, {"level1", r.level1_segments}}},
          {"divergence_seeds", r.seeds},
          {"charges", r.charges},
          {"seconds", r.seconds()},
          {"seconds_by_stage",
           {{"potential_field", r.seconds_field},
            {"critical_points", r.seconds_critical},
            {"pathlines", r.seconds_pathlines},
            {"skeleton_tree", r.seconds_tree}}}};
}

int run_skeleton(SkeletonArgs& a, const Globals& g) {
  // VTK XML polydata under another name would not open as what it is (ParaView goes by it).
  std::string ext = std::filesystem::path(a.output).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext != ".vtp")
    throw InputError(a.output, "strata skeleton writes VTK polydata: name the output NAME.vtp");
  ProgressBar bar(!g.quiet && ProgressBar::stderr_is_terminal());
  check_writable(a.output);  // before the work
  const Volume v = read_volume(a.file);
  const OuterMask om = make_outer_mask(v, a.file, a.outer, bar.callback());
  a.opt.use_fft = !a.direct;
  a.opt.max_bytes = static_cast<std::size_t>(a.max_memory_mib * 1024.0 * 1024.0);
  const SkeletonResult r = curve_skeleton(om.mask, a.opt, bar.callback());
  bar.finish();
  write_skeleton_vtp(a.output, r.tree);
  auto j = summary(r);
  j["output"] = a.output;
  j["order"] = a.opt.order;
  j["divergence_percent"] = a.opt.divergence_percent;
  if (a.json)
    std::cout << j.dump(2) << "\n";
  else
    std::cout << a.output << ": skeleton tree with " << r.tree.nodes.size() << " nodes ("
              << r.tree.leaves() << " leaves, " << r.tree.forks() << " forks), "
              << r.tree.branches.size() << " segments, " << r.seconds() << " s\n";
  return 0;
}

}  // namespace

Run add_skeleton(CLI::App& app, const Globals& g) {
  auto a = std::make_shared<SkeletonArgs>();
  auto* sub = app.add_subcommand(
      "skeleton", "Step 1: potential-field curve-skeleton and skeleton tree of the outer object");
  sub->add_option("FILE", a->file, "Volume")->required();
  sub->add_option("-o,--output", a->output, "Skeleton tree as VTK polydata (.vtp)")->required();
  add_outer_options(sub, a->outer, true, true);
  sub->add_option("--order", a->opt.order, "Potential field order m (1..10, paper: 6 or 10)")
      ->check(CLI::Range(1, 10));
  sub->add_option("--divergence", a->opt.divergence_percent,
                  "Percentage of low-divergence seeds for level 1 (paper: 45, 55, 60)")
      ->check(CLI::Range(0.0, 100.0));
  sub->add_flag("--direct", a->direct, "Direct-sum field instead of FFT (slow reference)");
  sub->add_option("--max-memory", a->max_memory_mib,
                  "Refuse (exit 2) if the field needs more than this many MiB (default: the "
                  "memory available)")
      ->check(CLI::Range(0.0, 1e9));
  sub->add_option(
         "--skeleton-open", a->opt.open_radius,
         "Compute the skeleton of the outer mask opened by this radius (voxels): no branches "
         "into thin appendages or surface noise; the tree stays inside the mask")
      ->check(CLI::Range(0, 64));
  sub->add_flag("--json", a->json, "Print a JSON summary");
  return [a, &g] { return run_skeleton(*a, g); };
}

}  // namespace strata::cli
