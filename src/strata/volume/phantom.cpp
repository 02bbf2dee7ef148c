#include "strata/volume/phantom.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <thread>
#include <variant>

#include "strata/util/error.h"
#include "strata/volume/vec3.h"

namespace strata {
namespace {

using json = nlohmann::json;
constexpr double kPi = std::numbers::pi;
constexpr double kLayerStep = 1000.0;

constexpr std::array<std::string_view, 6> kNames{"sphere", "onion", "cylinder",
                                                 "torus",  "hand",  "tooth"};

// ---- small vector helpers -----------------------------------------------------------------
double sgn(double x) { return x > 0 ? 1.0 : (x < 0 ? -1.0 : 0.0); }

// ---- primitives: signed distance in voxel units ------------------------------------------
struct Sphere {
  Vec3 c;
  double r;
};
struct Ellipsoid {
  Vec3 c, radii;
};
/// Convex hull of two balls (a, ra) and (b, rb): a capsule when ra == rb.
struct RoundCone {
  Vec3 a, b;
  double ra, rb;
};
/// Capped cylinder along z.
struct CylinderZ {
  Vec3 c;
  double r, half_height;
};
/// Tube of radius r around an arc of radius R in the plane z = c.z, centred on the +x direction,
/// spanning angles [-half_angle, half_angle], with round end caps; half_angle >= pi: closed torus.
struct ArcTube {
  Vec3 c;
  double R, r, half_angle;
};
using Primitive = std::variant<Sphere, Ellipsoid, RoundCone, CylinderZ, ArcTube>;

double sdf(const Sphere& s, const Vec3& p) { return norm(sub(p, s.c)) - s.r; }

double sdf(const Ellipsoid& e, const Vec3& p) {
  // First-order distance k0 (k0 - 1) / k1 (Quilez): exact zero set, unit gradient on the surface.
  const Vec3 q = sub(p, e.c);
  const Vec3 q1{q[0] / e.radii[0], q[1] / e.radii[1], q[2] / e.radii[2]};
  const Vec3 q2{q1[0] / e.radii[0], q1[1] / e.radii[1], q1[2] / e.radii[2]};
  const double k0 = norm(q1), k1 = norm(q2);
  if (k1 == 0.0) return -std::min({e.radii[0], e.radii[1], e.radii[2]});
  return k0 * (k0 - 1.0) / k1;
}

double sdf(const RoundCone& c, const Vec3& p) {
  // Exact distance to the convex hull of two balls (Quilez's sdRoundCone).
  const Vec3 ba = sub(c.b, c.a), pa = sub(p, c.a);
  const double l2 = dot(ba, ba), rr = c.ra - c.rb, a2 = l2 - rr * rr, il2 = 1.0 / l2;
  const double y = dot(pa, ba), z = y - l2;
  const Vec3 w = sub(scaled(pa, l2), scaled(ba, y));
  const double x2 = dot(w, w), y2 = y * y * l2, z2 = z * z * l2;
  const double k = sgn(rr) * rr * rr * x2;
  if (sgn(z) * a2 * z2 > k) return std::sqrt(x2 + z2) * il2 - c.rb;
  if (sgn(y) * a2 * y2 < k) return std::sqrt(x2 + y2) * il2 - c.ra;
  return (std::sqrt(x2 * a2 * il2) + y * rr) * il2 - c.ra;
}

double sdf(const CylinderZ& c, const Vec3& p) {
  const Vec3 q = sub(p, c.c);
  const double dx = std::hypot(q[0], q[1]) - c.r, dz = std::abs(q[2]) - c.half_height;
  return std::min(std::max(dx, dz), 0.0) + std::hypot(std::max(dx, 0.0), std::max(dz, 0.0));
}

double sdf(const ArcTube& t, const Vec3& p) {
  const Vec3 q = sub(p, t.c);
  const double rho = std::hypot(q[0], q[1]);
  if (t.half_angle >= kPi || std::abs(std::atan2(q[1], q[0])) <= t.half_angle)
    return std::hypot(rho - t.R, q[2]) - t.r;
  // Outside the arc's angular range the nearest point of the arc is its angularly nearest end.
  const double cs = std::cos(t.half_angle) * t.R, sn = std::sin(t.half_angle) * t.R;
  const double d1 = std::hypot(q[0] - cs, q[1] - sn, q[2]);
  const double d2 = std::hypot(q[0] - cs, q[1] + sn, q[2]);
  return std::min(d1, d2) - t.r;
}

struct Layer {
  std::vector<Primitive> parts;  ///< the layer is the union of its parts
  double sd(const Vec3& p) const {
    double d = 1e300;
    for (const auto& part : parts)
      d = std::min(d, std::visit([&](const auto& x) { return sdf(x, p); }, part));
    return d;
  }
};

struct Design {
  std::vector<Layer> layers;
  json facts;
};

// ---- option checks ------------------------------------------------------------------------
void check_options(const PhantomOptions& opt) {
  if (opt.size < 8 || opt.size > 1024)
    throw InputError("phantom", "size " + std::to_string(opt.size) + " is outside [8, 1024]");
  if (!(opt.noise_sigma >= 0.0) || !std::isfinite(opt.noise_sigma))
    throw InputError("phantom", "noise_sigma " + std::to_string(opt.noise_sigma) +
                                    " must be a finite number >= 0");
  if (!(opt.torus_closure > 0.0 && opt.torus_closure <= 1.0))
    throw InputError("phantom",
                     "torus_closure " + std::to_string(opt.torus_closure) + " must be in (0, 1]");
}

/// Placement shared by all kinds: the grid centre and a length scale `s` (about the size) chosen
/// so that an object of half-extent `half_extent * s` keeps `margin` voxels to the border voxels.
struct Frame {
  Vec3 c;
  double s, margin;
  Vec3 at(double x, double y, double z) const { return {c[0] + s * x, c[1] + s * y, c[2] + s * z}; }
};

Frame make_frame(int size, double half_extent) {
  const double n = static_cast<double>(size);
  const double margin = std::min(3.0, n / 8.0);
  const double half = (n - 1.0) / 2.0;
  return {{half, half, half}, std::min(n, (n - 1.0 - 2.0 * margin) / (2.0 * half_extent)), margin};
}

json layer_json(const std::string& name, int index) {
  return {{"name", name},
          {"isovalue", kLayerStep * index + kLayerStep / 2},
          {"value", kLayerStep * (index + 1)}};
}

json round_cone_json(const RoundCone& c) {
  if (c.ra == c.rb) return {{"a", c.a}, {"b", c.b}, {"radius", c.ra}};
  return {{"a", c.a}, {"b", c.b}, {"radius_a", c.ra}, {"radius_b", c.rb}};
}

/// The point where the axis of capsule a->b leaves its far cap.
Vec3 capsule_tip(const RoundCone& c) {
  const Vec3 d = sub(c.b, c.a);
  return add(c.b, scaled(d, c.rb / norm(d)));
}

// ---- the kinds ----------------------------------------------------------------------------
Design sphere_design(const PhantomOptions& opt) {
  const Frame f = make_frame(opt.size, 0.4);
  const double r = 0.4 * f.s;
  Design d;
  d.layers.push_back({{Sphere{f.c, r}}});
  json l = layer_json("sphere", 0);
  l["center"] = f.c;
  l["radius"] = r;
  l["volume"] = 4.0 / 3.0 * kPi * r * r * r;
  l["genus"] = 0;
  d.facts["layers"] = json::array({l});
  d.facts["genus"] = 0;
  d.facts["expected_skeleton"] = {{"nodes", 1}, {"center", f.c}};
  return d;
}

Design onion_design(const PhantomOptions& opt) {
  const Frame f = make_frame(opt.size, 0.42);
  const std::array<double, 3> fr{0.42, 0.30, 0.16};
  const std::array<const char*, 3> names{"outer shell", "middle shell", "core"};
  Design d;
  d.facts["layers"] = json::array();
  for (int i = 0; i < 3; ++i) {
    const double r = fr[i] * f.s;
    d.layers.push_back({{Sphere{f.c, r}}});
    json l = layer_json(names[i], i);
    l["center"] = f.c;
    l["radius"] = r;
    l["volume"] = 4.0 / 3.0 * kPi * r * r * r;
    l["genus"] = 0;
    d.facts["layers"].push_back(l);
  }
  d.facts["genus"] = 0;
  d.facts["expected_skeleton"] = {{"nodes", 1}, {"center", f.c}};
  return d;
}

Design cylinder_design(const PhantomOptions& opt) {
  const Frame f = make_frame(opt.size, 0.375);
  // Heights snapped so that the flat caps lie halfway between voxel centres (no ties at the
  // isovalue, and the voxel count of a layer is its volume up to the disc's lattice error).
  auto snap_height = [&](double h) {
    const double top = std::round(f.c[2] + h / 2 - 0.5) + 0.5;
    return 2.0 * (top - f.c[2]);
  };
  const std::array<double, 2> rad{0.25 * f.s, 0.125 * f.s},
      height{snap_height(0.75 * f.s), snap_height(0.55 * f.s)};
  const std::array<const char*, 2> names{"cylinder", "inner cylinder"};
  Design d;
  d.facts["layers"] = json::array();
  for (int i = 0; i < 2; ++i) {
    d.layers.push_back({{CylinderZ{f.c, rad[i], height[i] / 2}}});
    json l = layer_json(names[i], i);
    l["center"] = f.c;
    l["radius"] = rad[i];
    l["height"] = height[i];
    l["axis"] = Vec3{0, 0, 1};
    l["axis_endpoints"] = {add(f.c, Vec3{0, 0, -height[i] / 2}),
                           add(f.c, Vec3{0, 0, height[i] / 2})};
    l["volume"] = kPi * rad[i] * rad[i] * height[i];
    l["genus"] = 0;
    d.facts["layers"].push_back(l);
  }
  d.facts["genus"] = 0;
  // axis_endpoints are the caps' centres; a curve-skeleton of a flat-capped cylinder ends about
  // a radius before each cap (the medial axis of its end forks towards the rim there): the
  // medial segment is the part of the axis a skeleton can cover.
  const double r0 = rad[0], h0 = height[0] / 2;
  d.facts["expected_skeleton"] = {
      {"axis_endpoints", d.facts["layers"][0]["axis_endpoints"]},
      {"medial_segment",
       {add(f.c, Vec3{0, 0, -std::max(0.0, h0 - r0)}),
        add(f.c, Vec3{0, 0, std::max(0.0, h0 - r0)})}},
      {"note",
       "axis_endpoints are the caps' centres; a skeleton lies on the axis within medial_segment "
       "(the axis less a radius at each end), not necessarily over all of it"}};
  return d;
}

Design torus_design(const PhantomOptions& opt) {
  const Frame f = make_frame(opt.size, 0.4);
  const double R = 0.3 * f.s;
  const std::array<double, 2> tube{0.1 * f.s, 0.05 * f.s};
  // The inner segment covers 80% of the outer arc, centred on it (Fig. 13: an almost closed torus
  // containing another torus segment).
  const std::array<double, 2> closure{opt.torus_closure, 0.8 * opt.torus_closure};
  const std::array<const char*, 2> names{"torus", "inner torus segment"};
  Design d;
  d.facts["layers"] = json::array();
  int outer_genus = 0;
  json skeleton;
  for (int i = 0; i < 2; ++i) {
    const double half = closure[i] * kPi, r = tube[i];
    d.layers.push_back({{ArcTube{f.c, R, r, closure[i] >= 1.0 ? kPi : half}}});
    json l = layer_json(names[i], i);
    l["center"] = f.c;
    l["axis"] = Vec3{0, 0, 1};
    l["ring_radius"] = R;
    l["tube_radius"] = r;
    l["closure"] = closure[i];
    int genus = 0;
    if (closure[i] >= 1.0) {
      genus = 1;
      l["volume"] = 2.0 * kPi * kPi * R * r * r;
      if (i == 0) skeleton = {{"cycles", 1}, {"center", f.c}, {"ring_radius", R}};
    } else {
      const Vec3 e1 = add(f.c, Vec3{R * std::cos(half), R * std::sin(half), 0});
      const Vec3 e2 = add(f.c, Vec3{R * std::cos(half), -R * std::sin(half), 0});
      // The round end caps meet (closing the ring: genus 1) when the ends are within 2r.
      const double gap = norm(sub(e1, e2)) - 2.0 * r;
      l["arc_degrees"] = {-closure[i] * 180.0, closure[i] * 180.0};
      l["arc_endpoints"] = {e1, e2};
      l["end_gap"] = gap;
      if (gap <= 0) {
        genus = 1;
        l["volume"] = nullptr;  // the caps overlap: no simple closed form
      } else {
        l["volume"] = kPi * r * r * R * 2.0 * half + 4.0 / 3.0 * kPi * r * r * r;
      }
      if (i == 0)
        skeleton = genus == 1 ? json{{"cycles", 1}, {"center", f.c}, {"ring_radius", R}}
                              : json{{"cycles", 0}, {"endpoints", {e1, e2}}};
    }
    l["genus"] = genus;
    if (i == 0) outer_genus = genus;
    d.facts["layers"].push_back(l);
  }
  d.facts["genus"] = outer_genus;
  d.facts["expected_skeleton"] = skeleton;
  return d;
}

Design hand_design(const PhantomOptions& opt) {
  // Relative coordinates: x across the palm (thumb at -x), y along the fingers, z thickness.
  const Frame f = make_frame(opt.size, 0.4);
  const double ox = 0.05, oy = 0.04;  // centres the hand's bounding box
  auto at = [&](double x, double y) { return f.at(x + ox, y + oy, 0.0); };
  struct Finger {
    const char* name;
    double bx, by, angle_deg, length, radius;
  };
  const std::array<Finger, 5> fingers{{{"thumb", -0.12, -0.13, -75, 0.20, 0.042},
                                       {"index", -0.12, -0.02, -24, 0.27, 0.037},
                                       {"middle", -0.04, -0.03, -8, 0.33, 0.037},
                                       {"ring", 0.04, -0.03, 8, 0.31, 0.037},
                                       {"little", 0.12, -0.045, 24, 0.25, 0.035}}};
  const Ellipsoid palm{at(0, -0.06), {0.16 * f.s, 0.15 * f.s, 0.09 * f.s}};
  const RoundCone wrist{at(0, -0.12), at(0, -0.34), 0.055 * f.s, 0.055 * f.s};
  // Adjacent fingers do not touch (bases 0.08 apart, radii <= 0.037) and the thumb leaves the palm
  // clear of the index: crotches where two capsules meet just outside the palm make thin wedges
  // that voxelise into tunnels.  The voxelised hand and bone are genus 0 for sizes 40..256
  // (Euler characteristic checked).
  // Bones: the same axes, thinner, at least one voxel inside the flesh; a metacarpal joins each
  // finger bone to the middle of the palm bone.
  auto bone_radius = [&](double r) { return std::min(0.5 * r, r - 1.0); };
  const double palm_inset = std::max(1.5, 0.03 * f.s);
  const Ellipsoid palm_bone{
      palm.c, {palm.radii[0] - palm_inset, palm.radii[1] - palm_inset, palm.radii[2] - palm_inset}};
  const double wb = bone_radius(wrist.ra);
  const RoundCone wrist_bone{wrist.a, wrist.b, wb, wb};

  Design d;
  Layer flesh{{palm, wrist}}, bone{{palm_bone, wrist_bone}};
  json jf = json::array(), jb = json::array(), tips = json::array();
  for (const Finger& g : fingers) {
    const double a = g.angle_deg * kPi / 180.0;
    const RoundCone c{at(g.bx, g.by),
                      at(g.bx + g.length * std::sin(a), g.by + g.length * std::cos(a)),
                      g.radius * f.s, g.radius * f.s};
    const double br = bone_radius(c.ra);
    const RoundCone b{c.a, c.b, br, br};
    // The metacarpal joins the finger bone to the middle of the palm bone.
    const RoundCone m{palm_bone.c, c.a, br, br};
    flesh.parts.push_back(c);
    bone.parts.push_back(b);
    bone.parts.push_back(m);
    json j = round_cone_json(c);
    j["name"] = g.name;
    j["tip"] = capsule_tip(c);
    tips.push_back(j["tip"]);
    jf.push_back(j);
    json k = round_cone_json(b);
    k["name"] = g.name;
    k["metacarpal"] = round_cone_json(m);
    jb.push_back(k);
  }
  d.layers = {flesh, bone};
  json l0 = layer_json("hand", 0), l1 = layer_json("bone", 1);
  l0["palm"] = {{"center", palm.c}, {"radii", palm.radii}};
  l0["wrist"] = round_cone_json(wrist);
  l0["fingers"] = jf;
  l0["finger_tips"] = tips;
  l0["genus"] = 0;
  l1["palm"] = {{"center", palm_bone.c}, {"radii", palm_bone.radii}};
  l1["wrist"] = round_cone_json(wrist_bone);
  l1["fingers"] = jb;
  l1["genus"] = 0;
  d.facts["layers"] = {l0, l1};
  d.facts["genus"] = 0;
  json leaves = tips;
  leaves.push_back(capsule_tip(wrist));
  d.facts["expected_skeleton"] = {{"leaves", 6}, {"leaf_points", leaves}};
  return d;
}

Design tooth_design(const PhantomOptions& opt) {
  // Relative coordinates: z from the root tips (-) to the crown (+).
  const Frame f = make_frame(opt.size, 0.4);
  const double oz = 0.05;
  auto at = [&](double x, double z) { return f.at(x, 0.0, z + oz); };
  const double s = f.s;
  const double d1 = 0.03 * s;  // enamel thickness
  const Ellipsoid crown{at(0, 0.15), {0.25 * s, 0.22 * s, 0.18 * s}};
  std::array<RoundCone, 2> roots, dentin_roots, canals;
  for (int i = 0; i < 2; ++i) {
    const double side = i == 0 ? -1.0 : 1.0;
    const Vec3 a = at(side * 0.11, 0.05), b = at(side * 0.16, -0.37);
    roots[i] = {a, b, 0.10 * s, 0.06 * s};
    dentin_roots[i] = {a, b, 0.10 * s - d1, 0.06 * s - d1};
    // The canal runs from inside the pulp chamber 70% down the root, narrowing; it stays about
    // 0.025 s inside the dentin.
    canals[i] = {at(side * 0.09, 0.11), add(a, scaled(sub(b, a), 0.7)), 0.033 * s, 0.02 * s};
  }
  const Ellipsoid dentin_crown{crown.c,
                               {crown.radii[0] - d1, crown.radii[1] - d1, crown.radii[2] - d1}};
  const Ellipsoid chamber{at(0, 0.13), {0.13 * s, 0.09 * s, 0.07 * s}};
  Design d;
  d.layers = {Layer{{crown, roots[0], roots[1]}},
              Layer{{dentin_crown, dentin_roots[0], dentin_roots[1]}},
              Layer{{chamber, canals[0], canals[1]}}};
  json l0 = layer_json("enamel", 0), l1 = layer_json("dentin", 1), l2 = layer_json("pulp", 2);
  l0["crown"] = {{"center", crown.c}, {"radii", crown.radii}};
  l0["roots"] = {round_cone_json(roots[0]), round_cone_json(roots[1])};
  l1["crown"] = {{"center", dentin_crown.c}, {"radii", dentin_crown.radii}};
  l1["roots"] = {round_cone_json(dentin_roots[0]), round_cone_json(dentin_roots[1])};
  l2["chamber"] = {{"center", chamber.c}, {"radii", chamber.radii}};
  l2["canals"] = {round_cone_json(canals[0]), round_cone_json(canals[1])};
  for (json* l : {&l0, &l1, &l2}) (*l)["genus"] = 0;
  d.facts["layers"] = {l0, l1, l2};
  d.facts["genus"] = 0;
  d.facts["expected_skeleton"] = {{"root_tips", {capsule_tip(roots[0]), capsule_tip(roots[1])}},
                                  {"crown_center", crown.c}};
  return d;
}

Design design_of(PhantomKind kind, const PhantomOptions& opt) {
  check_options(opt);
  Design d;
  switch (kind) {
    case PhantomKind::sphere:
      d = sphere_design(opt);
      break;
    case PhantomKind::onion:
      d = onion_design(opt);
      break;
    case PhantomKind::cylinder:
      d = cylinder_design(opt);
      break;
    case PhantomKind::torus:
      d = torus_design(opt);
      break;
    case PhantomKind::hand:
      d = hand_design(opt);
      break;
    case PhantomKind::tooth:
      d = tooth_design(opt);
      break;
  }
  const std::int64_t n = opt.size;
  json facts = {{"kind", to_string(kind)}, {"size", opt.size},
                {"seed", opt.seed},        {"noise_sigma", opt.noise_sigma},
                {"dims", {n, n, n}},       {"spacing", {1, 1, 1}},
                {"origin", {0, 0, 0}}};
  if (kind == PhantomKind::torus) facts["torus_closure"] = opt.torus_closure;
  facts.update(d.facts);
  d.facts = std::move(facts);
  return d;
}

// ---- noise --------------------------------------------------------------------------------
std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// Standard normal deviate for voxel n: Box-Muller on two counter-based uniforms, so the value
/// depends only on (seed, n), never on the order of generation.
double gaussian(std::uint64_t key, std::uint64_t n) {
  const std::uint64_t h1 = splitmix64(key ^ splitmix64(2 * n));
  const std::uint64_t h2 = splitmix64(key ^ splitmix64(2 * n + 1));
  const double u1 = static_cast<double>((h1 >> 11) + 1) * 0x1.0p-53;  // (0, 1]
  const double u2 = static_cast<double>(h2 >> 11) * 0x1.0p-53;        // [0, 1)
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
}

}  // namespace

std::optional<PhantomKind> parse_phantom_kind(std::string_view name) {
  for (std::size_t i = 0; i < kNames.size(); ++i)
    if (kNames[i] == name) return static_cast<PhantomKind>(i);
  return std::nullopt;
}

std::string_view to_string(PhantomKind kind) { return kNames.at(static_cast<std::size_t>(kind)); }

std::vector<std::string_view> phantom_kinds() { return {kNames.begin(), kNames.end()}; }

int phantom_layer_count(PhantomKind kind) {
  switch (kind) {
    case PhantomKind::sphere:
      return 1;
    case PhantomKind::onion:
    case PhantomKind::tooth:
      return 3;
    default:
      return 2;
  }
}

PhantomDistance phantom_distance_field(PhantomKind kind, const PhantomOptions& opt) {
  auto layers = std::make_shared<const std::vector<Layer>>(design_of(kind, opt).layers);
  return [layers](int layer, const Vec3& p) {
    if (layer < 0 || layer >= static_cast<int>(layers->size()))
      throw InputError("phantom", "layer " + std::to_string(layer) + " is outside [0, " +
                                      std::to_string(layers->size()) + ")");
    return (*layers)[static_cast<std::size_t>(layer)].sd(p);
  };
}

double phantom_signed_distance(PhantomKind kind, const PhantomOptions& opt, int layer,
                               const Vec3& p) {
  return phantom_distance_field(kind, opt)(layer, p);
}

Phantom make_phantom(PhantomKind kind, const PhantomOptions& opt) {
  Design d = design_of(kind, opt);
  Geometry g;
  g.dims = {opt.size, opt.size, opt.size};
  Phantom out{Grid<float>(g, 0.0f), std::move(d.facts)};
  const std::uint64_t key = splitmix64(opt.seed);
  const auto n = static_cast<std::int64_t>(opt.size);

  auto slab = [&](std::int64_t k) {
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i) {
        const Vec3 p{static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)};
        double v = 0.0;
        for (const Layer& l : d.layers) {
          v += kLayerStep * std::clamp(0.5 - l.sd(p), 0.0, 1.0);
        }
        const std::size_t idx = g.linear(i, j, k);
        if (opt.noise_sigma > 0) v += opt.noise_sigma * gaussian(key, idx);
        out.volume.data[idx] = static_cast<float>(v);
      }
  };
  // Voxel values depend only on their index, so any split over threads gives the same bytes.
  const auto threads = static_cast<std::int64_t>(std::clamp<std::int64_t>(
      std::thread::hardware_concurrency(), 1, std::max<std::int64_t>(1, n / 16)));
  std::vector<std::thread> pool;
  for (std::int64_t t = 1; t < threads; ++t)
    pool.emplace_back([&, t] {
      for (std::int64_t k = t; k < n; k += threads) slab(k);
    });
  for (std::int64_t k = 0; k < n; k += threads) slab(k);
  for (auto& th : pool) th.join();
  return out;
}

Mask centred_ball(int r) {
  Geometry g;
  const int n = 2 * r + 3;
  g.dims = {n, n, n};
  Mask m(g);
  const int c = r + 1;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        m(i, j, k) = (i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c) <= r * r;
  return m;
}

}  // namespace strata
