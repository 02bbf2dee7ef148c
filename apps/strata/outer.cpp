#include "outer.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <iomanip>
#include <optional>
#include <set>
#include <sstream>
#include <utility>

#include "strata/skeleton/potential_field.h"
#include "strata/util/error.h"
#include "strata/volume/io.h"
#include "strata/volume/resample.h"
#include "strata/volume/stats.h"

namespace strata::cli {

namespace {

/// "iso:1500@0.4" -> {"iso:1500", 0.4}; "iso:1500" -> {"iso:1500", none}.
std::pair<std::string, std::optional<double>> split_layer_spec(const std::string& text) {
  const auto at = text.rfind('@');
  if (at == std::string::npos) return {text, std::nullopt};
  const std::string tail = text.substr(at + 1);
  char* end = nullptr;
  const double x = std::strtod(tail.c_str(), &end);
  if (tail.empty() || end != tail.c_str() + tail.size() || !(x > 0 && x < 1))
    throw InputError(text, "the layer's w after '@' must be a number strictly between 0 and 1");
  return {text.substr(0, at), x};
}

/// CLI11 validator around a throwing parse: the InputError's message, or "" when it parses.
CLI::Validator parses(const char* what, std::function<void(const std::string&)> parse) {
  return CLI::Validator(
      [parse](std::string& s) -> std::string {
        try {
          parse(s);
          return "";
        } catch (const InputError& e) {
          return e.what();
        }
      },
      what);
}

}  // namespace

CLI::Validator layer_spec_check() {
  return parses("SPEC[@W]", [](const std::string& s) { parse_spec(split_layer_spec(s).first); });
}

void add_outer_options(CLI::App* sub, OuterArgs& a, bool outer_required, bool any_topology) {
  sub->add_option("--outer", a.spec,
                  "Outer object: iso:V (value >= V), range:A:B, label:N, label:N:FILE (label N of "
                  "another file) or mask:FILE (its nonzero voxels)")
      ->required(outer_required)
      ->check(parses("SPEC", [](const std::string& s) { parse_spec(s); }));
  sub->add_flag("--largest", a.clean.largest, "Keep only the largest connected component");
  sub->add_flag("--fill-cavities", a.clean.fill_cavities, "Fill enclosed background cavities");
  sub->add_option("--open", a.clean.open_radius, "Morphological opening, ball radius in voxels")
      ->check(CLI::Range(0, 64));
  sub->add_option("--close", a.clean.close_radius, "Morphological closing, ball radius in voxels")
      ->check(CLI::Range(0, 64));
  a.offers_any_topology = any_topology;
  if (any_topology)
    sub->add_flag("--any-topology", a.any_topology,
                  "Do not require genus 0 (strata cut and parametrize need it; a skeleton of "
                  "another genus has loops)");
}

namespace {

// In MiB, the unit of --max-memory.
std::string mib_text(std::size_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f MiB", std::ceil(double(bytes) / (1024.0 * 1024.0)));
  return buf;
}

/// mask:FILE takes every nonzero voxel: of a label map (brain 1, skull 2) that merges its labels,
/// which is rarely what was meant.  Says so, with the labels and the spec that takes one.
void warn_if_label_map(const Volume& mv, const OuterSpec& spec) {
  // A label map: 2 to 8 distinct nonzero integers.  Not an anti-aliased or probability mask
  // (fractions, or more values), whose nonzero voxels are meant.
  std::set<double> labels;
  for (std::size_t n = 0; n < mv.size() && labels.size() <= 8; ++n) {
    const double x = mv.value(n);
    if (std::isnan(x) || x == 0) continue;
    if (x != std::round(x)) return;
    labels.insert(x);
  }
  if (labels.size() < 2 || labels.size() > 8) return;
  std::ostringstream list;
  list << std::setprecision(10);
  int shown = 0;
  for (const double x : labels) {
    if (shown == 4) break;
    list << (shown++ ? ", " : "") << x;
  }
  if (labels.size() > 4) list << ", ...";
  std::fprintf(stderr,
               "warning: %s: %s takes every nonzero voxel as the object, and the file holds %zu "
               "values (%s): label:N:%s takes one label\n",
               spec.file.c_str(), spec.text.c_str(), labels.size(), list.str().c_str(),
               spec.file.c_str());
}

// mask:FILE, on the scan's grid: a segmentation saved on its own grid (cropped to its extent,
// as segmentation tools export it, or with another origin) is moved there by world position;
// taking its voxels as the scan's would shift it (brain-skull-labels' BrainSkull.nrrd lies two
// voxels lower than its Brain.nrrd).  A file of the scan's dims that says nothing about its
// place (origin 0, identity directions: a raw export) is taken voxel for voxel, as before.
Mask mask_on_scan_grid(const OuterSpec& spec, const Geometry& scan, const std::string& file) {
  const Volume mv = read_volume(spec.file);
  if (spec.kind == OuterSpec::Kind::mask) warn_if_label_map(mv, spec);
  Mask m = classify(mv, spec);
  const Geometry& g = m.geom;
  if (g.dims == scan.dims && g.origin == Vec3{0, 0, 0} && g.direction == identity3()) {
    m.geom = scan;
    return m;
  }
  std::size_t lost = 0;
  Mask r;
  try {
    r = resample_mask_nearest(m, scan, &lost);
  } catch (const InputError& e) {
    throw InputError(spec.file, e.reason());
  }
  if (std::find(r.data.begin(), r.data.end(), 1) == r.data.end() && lost > 0)
    throw InputError(spec.file,
                     std::string("has no object voxel inside the grid of ").append(file) +
                         " (the mask lies elsewhere in space)");
  if (lost > 0)
    std::fprintf(
        stderr,
        "warning: %s: %zu of its object voxels lie outside the grid of %s and are left out\n",
        spec.file.c_str(), lost, file.c_str());
  return r;
}

// The object as make_outer_mask and downsample_inputs make it from the classified `raw` mask,
// with --close `close` instead of the one given: its handles.
int handles_with_close(const Mask& raw, const OuterArgs& a, int factor, int close) {
  MaskOptions o = a.clean;
  o.close_radius = close;
  Mask m = clean_mask(raw, o);
  if (factor > 1)
    m = clean_mask(downsample_mask(m, coarsened(m.geom, factor)),
                   {.largest = a.clean.largest, .fill_cavities = a.clean.fill_cavities});
  return analyze_topology(m).handles;
}

// For an object with handles: the smallest --close above the one given (at most 64) that seals
// them all, by doubling and then bisection (a closing and a topology count per step: about a
// second each at the brain-skull masks' 6 M voxels, 6-8 steps), so that the error names the
// radius to use instead of a guess that a user doubles run after run.  Bisection assumes that a
// larger ball seals what a smaller one does, which closings of segmentations almost always
// satisfy; 0 when 64 leaves a handle.
int sealing_close(const Mask& raw, const OuterArgs& a, int factor, const ProgressFn& progress) {
  int lo = a.clean.close_radius, hi = -1, step = 0;
  auto sealed = [&](int r) {
    if (progress) progress("sealing radius", std::min(0.95, 0.12 * ++step));
    return handles_with_close(raw, a, factor, r) == 0;
  };
  for (int r = std::max(2, 2 * lo);; r = std::min(64, 2 * r)) {
    if (sealed(r)) {
      hi = r;
      break;
    }
    lo = r;
    if (r == 64) break;
  }
  if (hi < 0) return 0;
  while (hi - lo > 1) {
    const int mid = (lo + hi) / 2;
    (sealed(mid) ? hi : lo) = mid;
  }
  if (progress) progress("sealing radius", 1.0);
  return hi;
}

// The genus-0 check, naming the file, the spec and a --downsample factor above 1.  With the
// classified mask `raw` (before cleaning), a handle's hint names the --close that seals it.
void check_genus0(const Topology& t, const OuterArgs& a, const std::string& file, int factor,
                  const Mask* raw = nullptr, const ProgressFn& progress = {}) {
  std::string subject = std::string(file).append(" (").append(a.spec);
  if (factor > 1) subject.append(", --downsample ").append(std::to_string(factor));
  try {
    // What else closes a handle depends on the spec: a threshold moves, a segmentation is
    // mended (holes through a skull's segmentation are handles).
    const std::string& s = a.spec;
    const std::string otherwise = s.rfind("iso:", 0) == 0     ? "another isovalue"
                                  : s.rfind("range:", 0) == 0 ? "another range"
                                                              : "a mask with its holes filled";
    const int sealing = t.handles > 0 && raw && a.clean.close_radius < 64
                            ? sealing_close(*raw, a, factor, progress)
                            : -1;
    require_genus0(t, subject.append(")"), a.clean.close_radius, otherwise, sealing);
  } catch (const InputError& e) {
    std::string reason = e.reason();
    // On the coarse grid the vote can close a gap or cut a bridge the scan's grid has.
    if (factor > 1) reason += "; a smaller --downsample keeps thin parts";
    // To look at the object as it is (classify -o, skeleton) before mending it.
    if (a.offers_any_topology) reason += " (--any-topology works on it as it is)";
    throw InputError(e.subject(), reason);
  }
}

}  // namespace

OuterMask make_outer_mask(const Volume& v, const std::string& file, const OuterArgs& a,
                          const ProgressFn& progress, const DownsampleRequest& ds) {
  const OuterSpec spec = parse_spec(a.spec);
  const int factor = parse_downsample(ds.text);
  if (progress) progress("classify", 0.0);
  Mask m = !spec.file.empty() ? mask_on_scan_grid(spec, v.geom(), file) : classify(v, spec);
  // A threshold at or below the scan's minimum takes the whole box, air and table included: a
  // genus-0 block that would be parametrized without complaint (classify says the high side).
  if ((spec.kind == OuterSpec::Kind::iso || spec.kind == OuterSpec::Kind::range) &&
      !m.data.empty() &&
      std::all_of(m.data.begin(), m.data.end(), [](std::uint8_t x) { return x != 0; })) {
    const VolumeStats st = compute_stats(v, 1);
    auto num = [](double x) {
      std::ostringstream os;
      os << std::setprecision(10) << x;
      return os.str();
    };
    throw InputError(
        "--outer " + a.spec,
        "every voxel of " + file + " is inside (its values run from " + num(st.min) + " to " +
            num(st.max) + "): the object would be the whole box; choose " +
            (spec.kind == OuterSpec::Kind::iso ? "a threshold" : "a range whose lower bound is") +
            " above " + num(st.min));
  }
  if (progress) progress("classify", 0.3);
  // Kept for a handle's hint (sealing_close), where the topology is checked.
  Mask raw;
  if (!a.any_topology) raw = m;
  m = clean_mask(std::move(m), a.clean);
  if (progress) progress("classify", 0.7);
  OuterMask out{std::move(m), {}, factor, {}, {}};
  if (factor == 0) {
    AutoDownsample pick = auto_downsample(out.mask, ds.max_bytes, ds.use_fft, file, progress);
    out.downsample = pick.factor;
    out.coarse_vote = std::move(pick.vote);
    if (!ds.quiet) {
      if (ds.bar) ds.bar->finish();
      const std::string limit = ds.max_bytes
                                    ? std::string("--max-memory ").append(mib_text(pick.limit))
                                    : mib_text(pick.limit).append(" available");
      std::fprintf(stderr, "--downsample auto: %d (the potential field needs %s; %s)\n",
                   pick.factor, mib_text(pick.need).c_str(), limit.c_str());
    }
  }
  if (out.downsample == 1) {
    out.topology = analyze_topology(out.mask);
    if (!a.any_topology) check_genus0(out.topology, a, file, 1, &raw, progress);
  } else {
    out.raw = std::move(raw);  // downsample_inputs checks the coarse grid's topology
  }
  if (progress) progress("classify", 1.0);
  return out;
}

LayerOfInterest make_layer_of_interest(const Volume& v, const std::string& file,
                                       const std::string& text, int close_radius) {
  const auto [spec_text, w] = split_layer_spec(text);
  const OuterSpec spec = parse_spec(spec_text);
  LayerOfInterest l;
  l.name = spec_text;
  l.w = w;
  l.region = !spec.file.empty() ? mask_on_scan_grid(spec, v.geom(), file) : classify(v, spec);
  l.region = clean_mask(std::move(l.region),
                        {.largest = true, .fill_cavities = true, .close_radius = close_radius});
  return l;
}

void downsample_inputs(OuterMask& outer, std::vector<LayerOfInterest>& layers, const OuterArgs& a,
                       const std::string& file, const ProgressFn& progress) {
  const int factor = outer.downsample;
  if (factor <= 1) return;
  const Geometry coarse = coarsened(outer.mask.geom, factor);
  Mask vote = outer.coarse_vote.size() == coarse.voxel_count()
                  ? std::move(outer.coarse_vote)
                  : downsample_mask(outer.mask, coarse);
  outer.coarse_vote = Mask();
  outer.mask = clean_mask(std::move(vote),
                          {.largest = a.clean.largest, .fill_cavities = a.clean.fill_cavities});
  outer.topology = analyze_topology(outer.mask);
  if (!a.any_topology)
    check_genus0(outer.topology, a, file, factor, outer.raw.data.empty() ? nullptr : &outer.raw,
                 progress);
  outer.raw = Mask();
  for (auto& l : layers)
    l.region =
        clean_mask(downsample_mask(l.region, coarse), {.largest = true, .fill_cavities = true});
}

namespace {

/// A CLI11 check by one of the parse functions here: its InputError's reason, or none.
CLI::Validator parse_check(int (*parse)(const std::string&)) {
  return CLI::Validator(
      [parse](std::string& t) {
        try {
          parse(t);
        } catch (const InputError& e) {
          return e.reason();
        }
        return std::string();
      },
      "");
}

}  // namespace

void add_downsample_option(CLI::App* sub, std::string& text, const std::string& help) {
  sub->add_option("--downsample", text, help)
      ->type_name("N|auto")
      ->check(parse_check(parse_downsample));
}

void add_skeleton_open_option(CLI::App* sub, std::string& text, const std::string& what) {
  sub->add_option("--skeleton-open", text,
                  "Compute the skeleton of " + what +
                      " opened by this radius (voxels of the grid parametrized).  auto: the "
                      "smallest of 0, 2, 4, 6, 8, 12, 16 whose seam tree and outer surface map "
                      "(steps 1-3) succeed without folding over more than 5 % of the surface "
                      "(else the least folded, with a warning)")
      ->type_name("R|auto")
      ->default_str("auto")
      ->check(parse_check(parse_skeleton_open));
}

int parse_skeleton_open(const std::string& text) {
  if (text == "auto") return -1;
  const bool digits =
      !text.empty() && text.size() <= 2 &&
      std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  const int n = digits ? std::stoi(text) : -1;
  if (n < 0 || n > 64)
    throw InputError("--skeleton-open",
                     "'" + text + "' is neither a radius from 0 to 64 (voxels) nor auto");
  return n;
}

void apply_skeleton_open(const std::string& text, PipelineOptions& opt) {
  const int n = parse_skeleton_open(text);
  opt.search_open = n < 0;
  opt.skeleton.open_radius = std::max(0, n);
}

int parse_downsample(const std::string& text) {
  if (text == "auto") return 0;
  const bool digits =
      !text.empty() && text.size() <= 2 &&
      std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
  const int n = digits ? std::stoi(text) : 0;
  if (n < 1 || n > 16)
    throw InputError("--downsample", "'" + text + "' is neither a factor from 1 to 16 nor auto");
  return n;
}

AutoDownsample auto_downsample(const Mask& outer, std::size_t max_bytes, bool use_fft,
                               const std::string& file, const ProgressFn& progress) {
  AutoDownsample r;
  r.limit = max_bytes ? max_bytes : available_memory_bytes();
  std::size_t at_full = 0;
  for (int n = 1; n <= 16; ++n) {
    if (progress) progress("downsample", double(n - 1) / 16.0);
    // The vote's mask, before the cleaning that can only shrink its box.
    Mask vote = n == 1 ? Mask() : downsample_mask(outer, coarsened(outer.geom, n));
    const std::size_t need = potential_field_need(n == 1 ? outer : vote, use_fft);
    if (n == 1) at_full = need;
    if (need <= r.limit) {
      r.factor = n;
      r.need = need;
      r.vote = std::move(vote);
      if (progress) progress("downsample", 1.0);
      return r;
    }
  }
  throw InputError(file, std::string("--downsample auto: even a factor of 16 needs more than ")
                             .append(mib_text(r.limit))
                             .append(" (")
                             .append(mib_text(at_full))
                             .append(" at the scan's resolution)"));
}

PipelineResult parametrize_with_hint(const Mask& outer, const std::vector<LayerOfInterest>& layers,
                                     const PipelineOptions& opt, const ProgressFn& progress,
                                     int downsample) {
  try {
    // make_outer_mask (or downsample_inputs, on the coarse grid) checked the topology, with
    // hints that name the options.
    PipelineOptions checked = opt;
    checked.check_genus0 = false;
    return parametrize_volume(outer, layers, checked, progress);
  } catch (const MemoryLimitError& e) {
    // The field's arrays grow with the object's bounding box (padded): a factor N takes a large
    // box's N^3 down, a small one's less.
    throw InputError(e.subject(),
                     e.reason() + (downsample > 1 ? "; a larger --downsample needs less"
                                                  : "; --downsample 2 needs up to 8x less"));
  }
}

/// A scan as the renderer sees it in the demo and a starter scene (parametrize --scene): the
/// cleaned outer mask at 1000 and the layers' regions at 2000, 3000 ..., smoothed by one 3^3 box
/// pass so that the gradients (shading) are not those of voxel steps.  The masks, not the raw
/// values, because --largest, --fill-cavities and --close changed what the object is (the airway
/// sealed, the table removed).
Grid<float> mask_volume(const Mask& outer, const std::vector<LayerOfInterest>& layers) {
  Grid<float> g;
  g.geom = outer.geom;
  g.data.assign(outer.data.size(), 0.0f);
  for (std::size_t n = 0; n < g.data.size(); ++n) {
    if (!outer.data[n]) continue;
    float x = 1000;
    for (const auto& l : layers) x += l.region.data[n] ? 1000.0f : 0.0f;
    g.data[n] = x;
  }
  const auto& d = g.geom.dims;
  Grid<float> s = g;
  for (std::int64_t k = 1; k + 1 < d[2]; ++k)
    for (std::int64_t j = 1; j + 1 < d[1]; ++j)
      for (std::int64_t i = 1; i + 1 < d[0]; ++i) {
        float sum = 0;
        for (int c = -1; c <= 1; ++c)
          for (int b = -1; b <= 1; ++b)
            for (int a = -1; a <= 1; ++a) sum += g.data[g.geom.linear(i + a, j + b, k + c)];
        s.data[g.geom.linear(i, j, k)] = sum / 27;
      }
  return s;
}

void add_seam_side_option(CLI::App* sub, std::string& letter) {
  sub->add_option("--seam-side", letter,
                  "Where the seam should run: L, R, A, P, S or I, the patient's side (P: the "
                  "back of a head); a file without patient axes takes its stored axes for "
                  "+x = L, +y = P, +z = S")
      ->check(CLI::IsMember({"L", "R", "A", "P", "S", "I"}, CLI::ignore_case));
}

Vec3 seam_side_direction(const std::string& letter, const Geometry& g) {
  if (letter.empty()) return {0, 0, 0};
  Vec3 world{0, 0, 0};
  switch (std::toupper(static_cast<unsigned char>(letter[0]))) {
    case 'L':
      world = {1, 0, 0};
      break;
    case 'R':
      world = {-1, 0, 0};
      break;
    case 'P':
      world = {0, 1, 0};
      break;
    case 'A':
      world = {0, -1, 0};
      break;
    case 'S':
      world = {0, 0, 1};
      break;
    case 'I':
      world = {0, 0, -1};
      break;
    default:
      throw InputError("--seam-side", "expected one of L, R, A, P, S, I, got " + letter);
  }
  // Along the index axes in physical units (SeamOptions::side): D^T dw (D's columns are unit
  // axis directions).
  Vec3 out{0, 0, 0};
  for (int a = 0; a < 3; ++a)
    for (int w = 0; w < 3; ++w)
      out[std::size_t(a)] += g.direction[std::size_t(3 * w + a)] * world[std::size_t(w)];
  return out;
}

}  // namespace strata::cli
