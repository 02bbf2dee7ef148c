// REPORT_DIR: report.json, index.md and index.html, and the PNGs they show.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <utility>

#include "strata/eval/baselines.h"
#include "strata/eval/evaluate.h"
#include "strata/util/atomic_file.h"
#include "strata/util/error.h"

namespace strata::eval {

namespace {

namespace fs = std::filesystem;

std::string fixed(double x, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << x;
  return s.str();
}

/// "lower", "within 10 %" or "N times as much": ours against theirs (lower is better).
std::string ratio_words(double ours, double theirs) {
  if (!std::isfinite(ours) && !std::isfinite(theirs)) return "both infinite";
  if (ours <= theirs) return "lower";
  if (!std::isfinite(ours) || !(theirs > 0)) return "higher";
  return ours <= 1.1 * theirs ? "within 10 %" : fixed(ours / theirs, 2) + " times as much";
}

/// Per surface, Strata's read-back uv against the best of CGAL's maps of the same cut mesh, in
/// words: what a reader who never read the paper needs from Table 1.
std::string reading_guide(const nlohmann::ordered_json& j) {
  std::ostringstream md;
  md << "## How to read this report\n\n"
     << "Stretch says how much a texture is stretched on each surface: 1 means none, lower is "
        "better. Strata's row reads the uv of the volume's parametrization back on the "
        "isosurface; CGAL's methods (Floater, conformal, ...) parametrize that same cut mesh "
        "directly, so they are the references a surface-only method would give. Raw L2 is the "
        "figure of the paper's Table 1; a few near-degenerate triangles can decide it, so the "
        "table adds L2 without the worst 0.1 % of the area and the median. Those leave the "
        "flipped triangles out, which favours a map that flips many; Sander et al. count a "
        "flipped triangle as infinite stretch, and so does the column `median, flips inf`, the "
        "fair robust comparison. Flipped "
        "triangles are where the texture is mirrored: in Strata's read-back they sit where thin "
        "parts fold on the voxel grid (on a head: the ears, the nostrils) and next to the seam "
        "band, while CGAL's maps of the mesh flip few or none (Floater's and the barycentric map, "
        "with their convex "
        "boundary, none in exact arithmetic). Figs. 18 and 17 describe "
        "this parametrization's interior; Figs. 13 and 11 (and the phantom curves of Fig. 18) "
        "are the paper's own experiments on built-in phantoms, not on this scan "
        "(`--phantom-size 0` leaves them out).\n\n";
  if (!j.contains("stretch")) return md.str();
  for (const auto& s : j["stretch"].items()) {
    const auto& m = s.value();
    if (!m.contains("strata")) continue;
    // The lowest of CGAL's methods by `figure`: its name (empty: none on this surface) and value.
    auto best_of = [&](const char* figure) {
      std::pair<std::string, double> b{"", 0};
      for (const std::string& key : baseline_methods())
        if (m.contains(key) && (b.first.empty() || m[key][figure].get<double>() < b.second))
          b = {key, m[key][figure].get<double>()};
      return b;
    };
    // Table 1's own figure first, against the lowest of CGAL's, with the paper's ratio beside
    // it: what a reader reproducing the table compares.
    const auto [raw_best, raw_theirs] = best_of("l2_raw");
    const auto& ours = m["strata"];
    const double raw = ours["l2_raw"].get<double>();
    md << "* `" << s.key() << "`: raw L2 (Table 1's figure) " << fixed(raw, 3) << " for Strata";
    if (!raw_best.empty())
      md << " against " << fixed(raw_theirs, 3) << " for " << raw_best
         << ", the lowest of CGAL's: " << ratio_words(raw, raw_theirs);
    if (m.contains("floater") && m["floater"]["l2_raw"].get<double>() > 0)
      md << "; " << fixed(raw / m["floater"]["l2_raw"].get<double>(), 2)
         << " times Floater's, where the paper's Table 1 has its technique at 1.17 times "
            "Floater's on the skin and 1.14 times on the brain";
    else
      md << " (no CGAL reference on this surface: see its line below the table)";
    const double l2 = ours["l2"].get<double>(), trimmed = ours["l2_trimmed"].get<double>();
    if (l2 > 2 * trimmed)
      md << "; a few near-degenerate triangles decide it: without the worst 0.1 % of the area, "
            "normalised L2 "
         << fixed(trimmed, 3) << " against " << fixed(l2, 3) << " with them";
    // The robust comparison, fair to a map that flips many triangles: Sander et al. give a
    // flipped triangle infinite stretch, so the median counts them as such.
    auto median_all = [](const nlohmann::ordered_json& v) {
      return v["l2_median_flips_infinite"].is_null() ? std::numeric_limits<double>::infinity()
                                                     : v["l2_median_flips_infinite"].get<double>();
    };
    std::pair<std::string, double> best{"", 0};
    for (const std::string& key : baseline_methods())
      if (m.contains(key) && (best.first.empty() || median_all(m[key]) < best.second))
        best = {key, median_all(m[key])};
    const double med = median_all(ours);
    md << "; median stretch, flipped triangles counted as infinite (Sander et al.), "
       << (std::isfinite(med) ? fixed(med, 3) : std::string("infinite"));
    if (!best.first.empty())
      md << " against " << (std::isfinite(best.second) ? fixed(best.second, 3) : "infinite")
         << " for " << best.first << ": " << ratio_words(med, best.second);
    md << "; " << fixed(100 * ours["flipped_area_fraction"].get<double>(), 1)
       << " % of Strata's area flipped (" << ours["flipped"].get<std::size_t>() << " triangles).\n";
  }
  md << "\n";
  return md.str();
}

std::string index_markdown(const EvalReport& r) {
  const auto& j = r.json;
  std::ostringstream md;
  md << "# Strata evaluation (§5.2 of the paper)\n\n";
  if (j.contains("input"))
    md << "Scan `" << j["input"].get<std::string>() << "`, parametrization `"
       << j["param"].get<std::string>() << "`.\n\n";
  if (j.contains("made_by"))
    md << "Made by Strata " << j["made_by"]["strata"].get<std::string>() << " with CGAL "
       << j["made_by"]["cgal"].get<std::string>() << "; the options are in `report.json` ("
       << "`options`, and the parametrization's own as `param_options`), Table 1 also as "
          "`table1.csv`.\n\n";
  md << reading_guide(j);
  md << "## Table 1: Sander et al.'s stretch\n\n"
     << "Each isosurface (marching tetrahedra, every " << j["options"]["step"].get<int>()
     << " voxel(s)) is cut along the seam (the triangles whose read-back uv jumps by tau = "
     << j["options"]["tau"].get<double>()
     << " or more, or whose cells straddle the seam, are removed); its largest component, "
        "holes closed by fans that are not measured, is parametrized by each method. `L2 raw` "
        "is the unnormalised L2 stretch (the numbers of the paper's Table 1, uv as each method "
        "produces it); `L2` and `Linf` are normalised so that 1 means isometric; `L2 99.9 %` is "
        "L2 without the worst 0.1 % of the surface area and `median` the area-weighted median of "
        "the triangles' L2 (both normalised): L2 is a mean of squares that a handful of "
        "near-degenerate uv triangles can decide; `flipped` counts triangles with reversed "
        "orientation in uv (left out of the sums).\n\n"
     << stretch_table_markdown(j) << "\n";
  for (const auto& s : j["surfaces"].items()) {
    const auto& v = s.value();
    md << "* `" << s.key() << "`: " << v.value("triangles", 0) << " triangles";
    if (v.contains("seam_triangles"))
      md << ", " << v["seam_triangles"].get<std::size_t>() << " straddle the seam ("
         << fixed(100 * v["seam_area_fraction"].get<double>(), 2) << " % of the area), "
         << v["invalid_triangles"].get<std::size_t>()
         << " without uv; cut surface: " << v["components"].get<int>() << " component(s), "
         << v["dropped_triangles"].get<std::size_t>() << " triangles dropped ("
         << fixed(100 * v["dropped_area_fraction"].get<double>(), 2) << " % of the area), "
         << v["holes_filled"].get<std::size_t>() << " hole(s) closed, "
         << (v["is_disc"].get<bool>() ? "a disc" : "not a disc");
    if (v.contains("baselines_error")) md << " (" << v["baselines_error"].get<std::string>() << ")";
    for (const auto& e : v.items())
      if (e.key().rfind("error_", 0) == 0)
        md << "; " << e.key().substr(6) << " failed: " << e.value().get<std::string>();
    md << ".\n";
  }
  // The measured discs as mesh files (--meshes), for a look at where the stretch is.
  {
    std::size_t i = 0;
    bool first = true;
    for (const auto& s : j["surfaces"].items()) {
      const std::string name = "mesh_" + std::to_string(i++) + ".vtp";
      if (!r.files.count(name)) continue;
      if (std::exchange(first, false))
        md << "\nMesh files (VTK PolyData, for ParaView; world coordinates): per vertex each "
              "method's `uv_M`, per triangle its normalised `l2_M` (NaN where flipped) and "
              "`flipped_M`, and `filler` on the fans that close holes:";
      md << " `" << name << "` (`" << s.key() << "`)";
    }
    if (!first) md << ".\n";
  }
  // Fig. 16: the checkerboards of every method on each surface.
  std::size_t index = 0;
  bool header = false;
  for (const auto& s : j["surfaces"].items()) {
    const std::string prefix = "checker_" + std::to_string(index++) + "_";
    if (!r.images.count(prefix + "strata.png")) continue;
    if (!std::exchange(header, true))
      md << "\n## Fig. 16: checkerboards\n\nEach method's uv (scaled to its bounding box; "
            "Strata's as read back) with 16 x 16 checks; grey: the seam band and the triangles "
            "not measured.\n\n";
    md << "`" << s.key() << "`:\n\n| ";
    std::string sep = "|";
    for (const std::string& m : table_methods())
      if (r.images.count(prefix + m + ".png")) md << m << " | ", sep += "---|";
    md << "\n" << sep << "\n| ";
    for (const std::string& m : table_methods())
      if (r.images.count(prefix + m + ".png")) md << "![](" << prefix << m << ".png) | ";
    md << "\n\n";
  }
  md << "\n## Fig. 18: delta profile\n\n"
     << "![delta profile](delta_profile.png)\n\n"
     << "Mean of |delta uv| / |delta p| (p in the scan's world units) between face-adjacent "
        "voxels per w bin, with a band of one standard deviation; x: w from 0 to 1, y: 0 to "
     << fixed(j["delta_profile"]["plot_y_max"].get<double>(), 4) << ".";
  if (j["delta_profile"].value("relative_to_outer_bin", false))
    md << " Each curve is divided by its own value in the outermost bin (`--delta-relative`): "
          "1 is the surface's distortion, 3 three times as much. Red: the input; blue: the "
          "capped-cylinder phantom's natural parametrization; green: the same phantom "
          "parametrized by the pipeline. `report.json` has the profiles as measured.\n\n";
  else
    md << " Red: the input, per world unit of the scan (mm for a scanner's file); blue: the "
          "capped-cylinder phantom's natural parametrization; green: the same phantom "
          "parametrized by the pipeline (both per voxel of the phantom): compare the curves' "
          "shapes, not their heights (`--delta-relative` puts them on one scale).\n\n";
  md << "## Fig. 17: w against harmonic w\n\n"
     << "![w histogram](w_histogram.png)\n\n"
     << "Fraction of the object's voxels per w bin (x: w from 0 to 1, y: 0 to "
     << fixed(j["w_histogram"]["plot_y_max"].get<double>(), 4)
     << "). Red: the pipeline's w; blue: harmonic w (Laplace, w = 0 on the skeleton, 1 on the "
        "outer surface, no layers of interest).";
  if (j["w_histogram"].contains("harmonic_solve")) {
    const auto sk = j["w_histogram"]["harmonic_solve"]["skeleton_voxels"].get<std::size_t>();
    if (sk <= 8)
      md << " The skeleton is " << sk << " voxel(s) here, a point (a ball's): harmonic w from a "
         << "point rises as 1 - r0 / r, so nearly all of it lies in the last bins. That is "
            "the harmonic map's own behaviour, more extreme than around a curve, not a failed "
            "solve.";
  }
  md << "\n\n"
     << "| the pipeline's w | harmonic w |\n|---|---|\n";
  for (const char* axis : {"z", "y"}) {
    md << "| ![](w_strata_" << axis << ".png) | ";
    if (r.images.count(std::string("w_harmonic_") + axis + ".png"))
      md << "![](w_harmonic_" << axis << ".png)";
    md << " |\n";
  }
  md << "\nMid slices across z and y; rainbow map: w = 0 red, w = 1 blue; black: outside "
        "the object.\n";
  if (j.contains("torus_series")) {
    md << "\n## Fig. 13: the torus series\n\n![torus series](torus_series.png)\n\n"
       << "The torus phantom from nearly open to nearly closed, parametrized by the pipeline. Red: "
          "the fraction of the parameter cube's 10^3 cells its voxels reach; blue: of the uv "
          "square's 10^2 cells; green: of the uv square by the inner torus segment's shell, "
          "a layer of interest (x: closure 0 to 1, y: 0 to 1). The segment's end caps meet "
          "from closure 0.892 on (its tube is a third of its ring's radius): a torus, genus 1, "
          "which the pipeline refuses.\n\n"
       << "| closure | cube coverage | uv coverage | flipped fraction | inner segment's w | "
          "its uv coverage |\n|---|---|---|---|---|---|\n";
    for (const auto& row : j["torus_series"]) {
      md << "| " << fixed(row["closure"].get<double>(), 2) << " | ";
      if (row.contains("error")) {
        md << row["error"].get<std::string>() << " | | | | |\n";
        continue;
      }
      md << fixed(row["cube_coverage"].get<double>(), 3) << " | "
         << fixed(row["uv_coverage"].get<double>(), 3) << " | "
         << fixed(row["flipped_fraction"].get<double>(), 4) << " | ";
      if (row.contains("layer_w"))
        md << fixed(row["layer_w"].get<double>(), 3) << " | "
           << fixed(row["layer_uv_coverage"].get<double>(), 2);
      else
        md << " | ";
      md << " |\n";
    }
  }
  if (j.contains("skeleton_sweep")) {
    md << "\n## Fig. 11: skeleton parameters\n\nThe curve-skeleton (red) and cut geometry (blue, "
          "translucent) of an elongated and a branching phantom for the paper's settings of the "
          "field order m and the share of low-divergence seeds (level 1), and m = 6 at 10 %, "
          "projected along each phantom's thinnest axis. Identical pictures are the same tree: "
          "the hand's does not change from 20-45 % on at m = 6 (by the phantom's size), at 10 % it "
          "has a finger less (the extra seeds' pathlines "
          "join branches it has), and seed shares that round to the same number of seeds give "
          "the same cylinder. The hand's cut sheets stand nearly edge-on to this view: they show "
          "as blue slivers beside the skeleton.\n\n"
       << "| phantom | m | divergence % | leaves | forks | branches | cut triangles | image |\n"
       << "|---|---|---|---|---|---|---|---|\n";
    for (const auto& c : j["skeleton_sweep"]) {
      md << "| " << c["phantom"].get<std::string>() << " | " << c["order"].get<int>() << " | "
         << fixed(c["divergence_percent"].get<double>(), 0) << " | "
         << c["leaves"].get<std::size_t>() << " | " << c["forks"].get<std::size_t>() << " | "
         << c["branches"].get<std::size_t>() << " | ";
      if (c.contains("error"))
        md << c["error"].get<std::string>();
      else
        md << c["cut_triangles"].get<std::size_t>();
      md << " | ![](" << c["image"].get<std::string>() << ") |\n";
    }
  }
  bool raycasts = false;
  for (const auto& [name, img] : r.images) raycasts = raycasts || name.rfind("raycast_", 0) == 0;
  if (raycasts) {
    md << "\n## Fig. 15: ray-cast checkerboards\n\nEach surface ray cast by the renderer "
          "(transfer function opaque from its isovalue up) with the checkerboard view of its "
          "<u,v> (16 x 8 squares), whether or not it was a layer of interest.\n\n";
    std::size_t i = 0;
    for (const auto& s : j["stretch"].items()) {
      const std::string name = "raycast_" + std::to_string(i++) + ".png";
      if (r.images.count(name)) md << "![" << s.key() << "](" << name << ")\n";
    }
  }
  return md.str();
}

// Markdown subset of index_markdown() to HTML: headings, images, tables, bullets, paragraphs.
std::string to_html(const std::string& md) {
  std::ostringstream h;
  h << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>Strata evaluation</title>"
       "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}table{border-collapse:"
       "collapse}td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}</style></head>"
       "<body>\n";
  auto inline_md = [](std::string s) {
    std::string out;
    bool code = false;
    for (std::size_t i = 0; i < s.size(); ++i) {
      if (s.compare(i, 2, "![") == 0) {
        const auto close = s.find("](", i), end = s.find(')', close);
        if (close != std::string::npos && end != std::string::npos) {
          out += "<img alt=\"" + s.substr(i + 2, close - i - 2) + "\" src=\"" +
                 s.substr(close + 2, end - close - 2) + "\">";
          i = end;
          continue;
        }
      }
      const char c = s[i];
      if (c == '`') {
        out += code ? "</code>" : "<code>";
        code = !code;
      } else if (c == '<') {
        out += "&lt;";
      } else if (c == '>') {
        out += "&gt;";
      } else if (c == '&') {
        out += "&amp;";
      } else {
        out += c;
      }
    }
    return out;
  };
  std::istringstream in(md);
  std::string line;
  bool list = false, table = false;
  while (std::getline(in, line)) {
    const bool is_row = !line.empty() && line[0] == '|';
    const bool is_item = line.rfind("* ", 0) == 0;
    if (list && !is_item) h << "</ul>\n", list = false;
    if (table && !is_row) h << "</table>\n", table = false;
    if (line.empty()) continue;
    if (line.rfind("## ", 0) == 0) {
      h << "<h2>" << inline_md(line.substr(3)) << "</h2>\n";
    } else if (line.rfind("# ", 0) == 0) {
      h << "<h1>" << inline_md(line.substr(2)) << "</h1>\n";
    } else if (is_item) {
      if (!list) h << "<ul>\n", list = true;
      h << "<li>" << inline_md(line.substr(2)) << "</li>\n";
    } else if (is_row) {
      if (line.find("---") != std::string::npos) continue;
      if (!table) h << "<table>\n", table = true;
      h << "<tr>";
      std::size_t a = 1;
      for (std::size_t b; (b = line.find('|', a)) != std::string::npos; a = b + 1)
        h << "<td>" << inline_md(line.substr(a, b - a)) << "</td>";
      h << "</tr>\n";
    } else {
      h << "<p>" << inline_md(line) << "</p>\n";
    }
  }
  if (list) h << "</ul>\n";
  if (table) h << "</table>\n";
  h << "</body></html>\n";
  return h.str();
}

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  if (!f) throw InputError(p.string(), "cannot write");
}

}  // namespace

fs::path check_report_dir(const fs::path& dir_arg) {
  std::error_code ec;
  fs::path dir = dir_arg.lexically_normal();
  if (!dir.empty() && dir.filename().empty()) dir = dir.parent_path();  // "out/" -> "out"
  if (dir.empty() || dir.filename() == "." || dir.filename() == "..")
    throw InputError(dir_arg.string(), "name a report folder (it is replaced as a whole)");
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw InputError(dir.string(), "exists and is not a folder");
    if (!fs::is_empty(dir, ec) && !fs::exists(dir / "report.json", ec))
      throw InputError(dir.string(), "exists, is not empty and holds no report.json");
  }
  // The report is written beside it first (NAME.tmp-report), then moved into place.
  try {
    check_writable_folder(dir);
    check_writable_folder(dir.has_parent_path() ? dir.parent_path() : fs::path("."));
  } catch (const InputError& e) {
    throw InputError(dir.string(), e.reason());
  }
  return dir;
}

void write_report(const fs::path& dir_arg, const EvalReport& r) {
  std::error_code ec;
  const fs::path dir = check_report_dir(dir_arg);
  const fs::path parent = dir.has_parent_path() ? dir.parent_path() : fs::path(".");
  const fs::path tmp = parent / (dir.filename().string() + ".tmp-report");
  fs::remove_all(tmp, ec);
  fs::create_directories(tmp, ec);
  if (ec) throw InputError(tmp.string(), "cannot create the folder: " + ec.message());
  try {
    write_file(tmp / "report.json", r.json.dump(2) + "\n");
    const std::string md = index_markdown(r);
    write_file(tmp / "index.md", md);
    write_file(tmp / "index.html", to_html(md));
    write_file(tmp / "table1.csv", stretch_table_csv(r.json));
    for (const auto& [name, img] : r.images) render::write_png(tmp / name, img);
    for (const auto& [name, bytes] : r.files) write_file(tmp / name, bytes);
  } catch (...) {
    fs::remove_all(tmp, ec);
    throw;
  }
  fs::remove_all(dir, ec);
  fs::rename(tmp, dir, ec);
  if (ec) throw InputError(dir.string(), "cannot move the report into place: " + ec.message());
}

}  // namespace strata::eval
