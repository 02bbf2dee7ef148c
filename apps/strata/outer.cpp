#include "outer.h"

#include <cstdlib>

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

OuterMask make_outer_mask(const Volume& v, const std::string& file, const OuterArgs& a,
                          const ProgressFn& progress) {
  const OuterSpec spec = parse_spec(a.spec);
  if (progress) progress("classify", 0.0);
  Mask m;
  if (spec.kind == OuterSpec::Kind::mask) {
    const Volume mv = read_volume(spec.file);
    if (mv.geom().dims != v.geom().dims)
      throw InputError(spec.file, "mask dims differ from those of " + file);
    m = classify(mv, spec);
    m.geom = v.geom();
  } else {
    m = classify(v, spec);
  }
  if (progress) progress("classify", 0.3);
  m = clean_mask(std::move(m), a.clean);
  if (progress) progress("classify", 0.7);
  OuterMask out{std::move(m), {}};
  out.topology = analyze_topology(out.mask);
  if (progress) progress("classify", 1.0);
  if (!a.any_topology) require_genus0(out.topology, file + " (" + a.spec + ")");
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
  if (spec.kind == OuterSpec::Kind::mask) {
    const Volume mv = read_volume(spec.file);
    if (mv.geom().dims != v.geom().dims)
      throw InputError(spec.file, "mask dims differ from those of " + file);
    l.region = classify(mv, spec);
    l.region.geom = v.geom();
  } else {
    l.region = classify(v, spec);
  }
  l.region = clean_mask(std::move(l.region),
                        {.largest = true, .fill_cavities = true, .close_radius = close_radius});
  return l;
}

void downsample_inputs(OuterMask& outer, std::vector<LayerOfInterest>& layers, int factor,
                       const OuterArgs& a, const std::string& what) {
  const Geometry coarse = coarsened(outer.mask.geom, factor);
  outer.mask = clean_mask(downsample_mask(outer.mask, coarse),
                          {.largest = a.clean.largest, .fill_cavities = a.clean.fill_cavities});
  outer.topology = analyze_topology(outer.mask);
  if (!a.any_topology) require_genus0(outer.topology, what);
  for (auto& l : layers)
    l.region =
        clean_mask(downsample_mask(l.region, coarse), {.largest = true, .fill_cavities = true});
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
