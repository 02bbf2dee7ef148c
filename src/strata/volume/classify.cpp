#include "strata/volume/classify.h"

#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>
#include <system_error>

#include "strata/util/error.h"
#include "strata/volume/morphology.h"

namespace strata {
namespace {

constexpr const char* kForms = "expected iso:V, range:A:B, label:N, label:N:FILE or mask:FILE";

std::string with_forms(const std::string& what) { return what + " (" + std::string(kForms) + ")"; }

double parse_number(std::string_view all, std::string_view kind, std::string_view s) {
  if (s.empty())
    throw InputError(std::string(all), with_forms(std::string(kind) + " needs a number after ':'"));
  double x = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
  if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(x))
    throw InputError(std::string(all),
                     with_forms("'" + std::string(s) + "' is not a finite number"));
  return x;
}

double parse_integer(std::string_view all, std::string_view s) {
  if (s.empty()) throw InputError(std::string(all), with_forms("label needs an integer after ':'"));
  long long x = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
  if (ec != std::errc() || ptr != s.data() + s.size())
    throw InputError(std::string(all),
                     with_forms("label needs an integer, got '" + std::string(s) + "'"));
  return static_cast<double>(x);
}

std::string format(double x) {
  std::ostringstream os;
  os.precision(10);
  os << x;
  return os.str();
}

}  // namespace

OuterSpec parse_spec(std::string_view text) {
  OuterSpec spec;
  spec.text = std::string(text);
  const auto colon = text.find(':');
  if (colon == std::string_view::npos)
    throw InputError(spec.text, with_forms("missing ':' after the kind"));
  const std::string_view kind = text.substr(0, colon), rest = text.substr(colon + 1);
  if (kind == "iso") {
    spec.kind = OuterSpec::Kind::iso;
    spec.a = parse_number(text, kind, rest);
  } else if (kind == "range") {
    spec.kind = OuterSpec::Kind::range;
    const auto colon2 = rest.find(':');
    if (colon2 == std::string_view::npos)
      throw InputError(spec.text, with_forms("range needs two numbers A:B"));
    spec.a = parse_number(text, kind, rest.substr(0, colon2));
    spec.b = parse_number(text, kind, rest.substr(colon2 + 1));
    if (spec.a > spec.b)
      throw InputError(spec.text,
                       "range:A:B needs A <= B, got " + format(spec.a) + " > " + format(spec.b));
  } else if (kind == "label") {
    spec.kind = OuterSpec::Kind::label;
    // label:N:FILE: label N of another file (a label map beside the scan); N is an integer, so
    // the first colon after it ends it and FILE may contain ':'.
    const auto colon2 = rest.find(':');
    spec.a = parse_integer(text, rest.substr(0, colon2));
    if (colon2 != std::string_view::npos) {
      spec.file = std::string(rest.substr(colon2 + 1));
      if (spec.file.empty())
        throw InputError(spec.text, with_forms("label:N:FILE needs a file name after N"));
    }
  } else if (kind == "mask") {
    spec.kind = OuterSpec::Kind::mask;
    if (rest.empty()) throw InputError(spec.text, with_forms("mask needs a file name after ':'"));
    spec.file = std::string(rest);
  } else {
    throw InputError(spec.text, with_forms("unknown kind '" + std::string(kind) + "'"));
  }
  return spec;
}

Mask classify(const Volume& v, const OuterSpec& spec) {
  Mask out(v.geom(), 0);
  const double a = spec.a, b = spec.b;
  std::size_t inside = 0;
  std::visit(
      [&](const auto& g) {
        for (std::size_t n = 0; n < g.data.size(); ++n) {
          const double x = static_cast<double>(g.data[n]);
          bool in = false;
          switch (spec.kind) {
            case OuterSpec::Kind::iso:
              in = x >= a;
              break;
            case OuterSpec::Kind::range:
              in = a <= x && x <= b;
              break;
            case OuterSpec::Kind::label:
              in = x == a;
              break;
            case OuterSpec::Kind::mask:
              in = x != 0 && !std::isnan(x);
              break;
          }
          out.data[n] = in;
          inside += in;
        }
      },
      v.grid);
  if (inside > 0) return out;

  // Empty: say what the data holds so the user can pick a sensible value.
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t n = 0; n < v.size(); ++n) {
    const double x = v.value(n);
    if (std::isnan(x)) continue;
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  const std::string range =
      lo <= hi ? "the volume's values range from " + format(lo) + " to " + format(hi)
               : "the volume has no finite value";
  if (spec.kind == OuterSpec::Kind::mask)
    throw InputError(spec.text,
                     "mask is empty: the mask file has no nonzero voxel (" + range + ")");
  throw InputError(spec.text, "mask is empty: no voxel matches " + spec.text + " (" + range +
                                  "); choose a value inside that range");
}

Mask clean_mask(Mask m, const MaskOptions& o) {
  if (o.close_radius != 0) m = close(m, o.close_radius);
  if (o.open_radius != 0) m = open(m, o.open_radius);
  if (o.fill_cavities) m = fill_cavities(m);
  if (o.largest) m = largest_component(m);
  return m;
}

}  // namespace strata
