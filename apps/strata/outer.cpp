#include "outer.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "strata/skeleton/potential_field.h"
#include "strata/util/error.h"
#include "strata/volume/io.h"
#include "strata/volume/resample.h"

namespace strata::cli {

void add_outer_options(CLI::App* sub, OuterArgs& a, bool outer_required) {
  sub->add_option("--outer", a.spec,
                  "Outer object: iso:V (value >= V), range:A:B, label:N or mask:FILE")
      ->required(outer_required);
  sub->add_flag("--largest", a.clean.largest, "Keep only the largest connected component");
  sub->add_flag("--fill-cavities", a.clean.fill_cavities, "Fill enclosed background cavities");
  sub->add_option("--open", a.clean.open_radius, "Morphological opening, ball radius in voxels")
      ->check(CLI::Range(0, 64));
  sub->add_option("--close", a.clean.close_radius, "Morphological closing, ball radius in voxels")
      ->check(CLI::Range(0, 64));
  sub->add_flag("--any-topology", a.any_topology,
                "Do not require genus 0 (the parametrization needs it; classify can skip it)");
}

namespace {

// mask:FILE, on the scan's grid: a segmentation saved on its own grid (cropped to its extent,
// as segmentation tools export it, or with another origin) is moved there by world position;
// taking its voxels as the scan's would shift it (brain-skull-labels' BrainSkull.nrrd lies two
// voxels lower than its Brain.nrrd).
Mask mask_on_scan_grid(const OuterSpec& spec, const Geometry& scan, const std::string& file) {
  const Volume mv = read_volume(spec.file);
  const Mask m = classify(mv, spec);
  Mask r = resample_mask_nearest(m, scan);
  if (!m.geom.same_grid(scan) && std::find(r.data.begin(), r.data.end(), 1) == r.data.end())
    throw InputError(spec.file,
                     std::string("has no object voxel inside the grid of ").append(file) +
                         " (the mask lies elsewhere in space)");
  return r;
}

// The genus-0 check, naming the file, the spec and a --downsample factor above 1.
void check_genus0(const Topology& t, const OuterArgs& a, const std::string& file, int factor) {
  std::string subject = std::string(file).append(" (").append(a.spec);
  if (factor > 1) subject.append(", --downsample ").append(std::to_string(factor));
  require_genus0(t, subject.append(")"), a.clean.close_radius);
}

}  // namespace

OuterMask make_outer_mask(const Volume& v, const std::string& file, const OuterArgs& a,
                          const ProgressFn& progress, bool defer_topology) {
  const OuterSpec spec = parse_spec(a.spec);
  if (progress) progress("classify", 0.0);
  Mask m = spec.kind == OuterSpec::Kind::mask ? mask_on_scan_grid(spec, v.geom(), file)
                                              : classify(v, spec);
  if (progress) progress("classify", 0.3);
  m = clean_mask(std::move(m), a.clean);
  if (progress) progress("classify", 0.7);
  OuterMask out{std::move(m), {}};
  if (!defer_topology) out.topology = analyze_topology(out.mask);
  if (progress) progress("classify", 1.0);
  if (!defer_topology && !a.any_topology) check_genus0(out.topology, a, file, 1);
  return out;
}

LayerOfInterest make_layer_of_interest(const Volume& v, const std::string& file,
                                       const std::string& text, int close_radius) {
  std::string spec_text = text;
  std::optional<double> w;
  const auto at = text.rfind('@');
  if (at != std::string::npos) {
    const std::string tail = text.substr(at + 1);
    char* end = nullptr;
    const double x = std::strtod(tail.c_str(), &end);
    if (tail.empty() || end != tail.c_str() + tail.size() || !(x > 0 && x < 1))
      throw InputError(text, "the layer's w after '@' must be a number strictly between 0 and 1");
    w = x;
    spec_text = text.substr(0, at);
  }
  const OuterSpec spec = parse_spec(spec_text);
  LayerOfInterest l;
  l.name = spec_text;
  l.w = w;
  l.region = spec.kind == OuterSpec::Kind::mask ? mask_on_scan_grid(spec, v.geom(), file)
                                                : classify(v, spec);
  l.region = clean_mask(std::move(l.region),
                        {.largest = true, .fill_cavities = true, .close_radius = close_radius});
  return l;
}

void downsample_inputs(OuterMask& outer, std::vector<LayerOfInterest>& layers, int factor,
                       const OuterArgs& a, const std::string& file) {
  const Geometry coarse = coarsened(outer.mask.geom, factor);
  outer.mask = clean_mask(downsample_mask(outer.mask, coarse),
                          {.largest = a.clean.largest, .fill_cavities = a.clean.fill_cavities});
  outer.topology = analyze_topology(outer.mask);
  if (!a.any_topology) check_genus0(outer.topology, a, file, factor);
  for (auto& l : layers)
    l.region =
        clean_mask(downsample_mask(l.region, coarse), {.largest = true, .fill_cavities = true});
}

void add_downsample_option(CLI::App* sub, std::string& text, const std::string& help) {
  sub->add_option("--downsample", text, help)
      ->type_name("N|auto")
      ->check(CLI::Validator(
          [](std::string& t) {
            try {
              parse_downsample(t);
            } catch (const InputError& e) {
              return e.reason();
            }
            return std::string();
          },
          "N|auto"));
}

int parse_downsample(const std::string& text) {
  if (text == "auto") return 0;
  char* end = nullptr;
  const long n = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || end != text.c_str() + text.size() || n < 1 || n > 16)
    throw InputError("--downsample", "'" + text + "' is neither a factor from 1 to 16 nor auto");
  return int(n);
}

namespace {

// In MiB, the unit of --max-memory.
std::string mib_text(std::size_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.0f MiB", std::ceil(double(bytes) / (1024.0 * 1024.0)));
  return buf;
}

}  // namespace

int auto_downsample(const Mask& outer, std::size_t max_bytes, const std::string& file,
                    std::size_t* need) {
  const std::size_t limit = max_bytes ? max_bytes : available_memory_bytes();
  std::size_t n1 = 0;
  for (int n = 1; n <= 16; ++n) {
    // The vote's mask, before the cleaning that can only shrink its box.
    const std::size_t b =
        n == 1 ? potential_field_need(outer, true)
               : potential_field_need(downsample_mask(outer, coarsened(outer.geom, n)), true);
    if (n == 1) n1 = b;
    if (b <= limit) {
      if (need) *need = b;
      return n;
    }
  }
  throw InputError(file, std::string("--downsample auto: even a factor of 16 needs more than ")
                             .append(mib_text(limit))
                             .append(" (")
                             .append(mib_text(n1))
                             .append(" at the scan's resolution)"));
}

int apply_downsample(OuterMask& outer, std::vector<LayerOfInterest>& layers,
                     const std::string& text, std::size_t max_bytes, const OuterArgs& a,
                     const std::string& file, ProgressBar& bar, bool quiet) {
  int n = parse_downsample(text);
  if (n == 0) {
    std::size_t need = 0;
    n = auto_downsample(outer.mask, max_bytes, file, &need);
    if (!quiet) {
      bar.finish();
      const std::string limit = max_bytes ? std::string("--max-memory ").append(mib_text(max_bytes))
                                          : mib_text(available_memory_bytes()).append(" available");
      std::fprintf(stderr, "--downsample auto: %d (the potential field needs %s; %s)\n", n,
                   mib_text(need).c_str(), limit.c_str());
    }
  }
  if (n > 1) {
    downsample_inputs(outer, layers, n, a, file);
  } else {
    outer.topology = analyze_topology(outer.mask);
    if (!a.any_topology) check_genus0(outer.topology, a, file, 1);
  }
  return n;
}

PipelineResult parametrize_with_hint(const Mask& outer, const std::vector<LayerOfInterest>& layers,
                                     const PipelineOptions& opt, const ProgressFn& progress,
                                     int downsample) {
  try {
    return parametrize_volume(outer, layers, opt, progress);
  } catch (const MemoryLimitError& e) {
    // The field's arrays grow with the object's bounding box (padded): a factor N takes a large
    // box's N^3 down, a small one's less.
    throw InputError(e.subject(),
                     e.reason() + (downsample > 1 ? "; a larger --downsample needs less"
                                                  : "; --downsample 2 needs up to 8x less"));
  }
}

}  // namespace strata::cli
