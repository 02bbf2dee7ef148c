// Volumetric illumination benchmark ([UBAT] Fig. 9): the light volume's update (classification
// onto its grid, then the plane-by-plane propagation, on 1 thread and on all; the renderer's
// whole update including the upload) and the ms per 512x512 frame with Phong shading and with
// volumetric illumination (camera orbiting, light volume cached), on the cranium CT (a 128^3
// sphere phantom when it is absent).  Prints a markdown table for docs/benchmarks.md.  Run:
//   build/release/bench/strata_bench_illumination [SHARED_DATA_DIR]
#include <glad/gl.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "bench_util.h"
#include "strata/render/cpu_sampler.h"
#include "strata/render/gl/context.h"
#include "strata/render/illumination.h"
#include "strata/render/renderer.h"
#include "strata/volume/phantom.h"

using namespace strata;
using namespace strata::render;
namespace fs = std::filesystem;

namespace {

constexpr int kRuns = 5;

double median(std::vector<double> t) {
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

double median_ms(const std::function<void()>& f) {
  std::vector<double> t;
  for (int i = 0; i < kRuns; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    t.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  return median(t);
}

// The propagation as a GL compute shader, one dispatch per plane (the design alternative to the
// CPU sweep, measured here only): the same sweep plan and taps, buffers in SSBOs.
const char* kPropagateCs = R"(#version 450 core
layout(local_size_x = 8, local_size_y = 8) in;
layout(std430, binding = 0) readonly buffer Ext { vec4 ext[]; };  // rgb colour, a alpha
layout(std430, binding = 1) writeonly buffer Light { vec4 light[]; };
layout(std430, binding = 2) readonly buffer Prev { vec4 prev[]; };
layout(std430, binding = 3) writeonly buffer Cur { vec4 cur[]; };
uniform ivec3 u_stride;  // of the sweep axis and the plane's two axes
uniform ivec2 u_n;
uniform int u_plane, u_first;
uniform vec2 u_offset;
uniform vec2 u_occ[8];
uniform vec2 u_sc[4];
uniform float u_exponent, u_chroma;
vec4 lookup(vec2 p) {
  vec2 f0 = floor(p), f = p - f0;
  ivec2 i0 = ivec2(f0);
  vec4 acc = vec4(0);
  for (int k = 0; k < 4; ++k) {
    ivec2 q = i0 + ivec2(k & 1, k >> 1);
    float w = ((k & 1) != 0 ? f.x : 1.0 - f.x) * ((k >> 1) != 0 ? f.y : 1.0 - f.y);
    bool inside = all(greaterThanEqual(q, ivec2(0))) && all(lessThan(q, u_n));
    acc += w * (inside ? prev[q.x + u_n.x * q.y] : vec4(1));
  }
  return acc;
}
void main() {
  ivec2 bc = ivec2(gl_GlobalInvocationID.xy);
  if (any(greaterThanEqual(bc, u_n))) return;
  vec4 inl = vec4(1);
  if (u_first == 0) {
    vec2 x = vec2(bc) + u_offset;
    vec4 c = lookup(x), occ = c, sc = c;
    for (int j = 0; j < 8; ++j) occ += lookup(x + u_occ[j]);
    for (int j = 0; j < 4; ++j) sc += lookup(x + u_sc[j]);
    inl = vec4(sc.rgb / 5.0, occ.a / 9.0);
  }
  int at = u_plane * u_stride.x + bc.x * u_stride.y + bc.y * u_stride.z;
  light[at] = inl;
  vec4 e = ext[at];
  float a = clamp(e.a, 0.0, 1.0);
  vec4 o = inl;
  if (a > 0.0) {
    o.a *= pow(1.0 - a, u_exponent);
    o.rgb *= pow(1.0 - a * clamp(1.0 - u_chroma * e.rgb, 0.0, 1.0), vec3(u_exponent));
  }
  cur[bc.x + u_n.x * bc.y] = o;
}
)";

struct GpuResult {
  double ms = 0, max_diff = 0;  ///< propagation time; largest difference to the CPU sweep
};

GpuResult gpu_propagate(const Extinction& e, const Illumination& il, const LightVolume& cpu) {
  const GLuint cs = glCreateShader(GL_COMPUTE_SHADER);
  glShaderSource(cs, 1, &kPropagateCs, nullptr);
  glCompileShader(cs);
  GLint ok = 0;
  glGetShaderiv(cs, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    char log[4096];
    glGetShaderInfoLog(cs, sizeof log, nullptr, log);
    throw std::runtime_error(std::string("compute shader: ") + log);
  }
  const GLuint prog = glCreateProgram();
  glAttachShader(prog, cs);
  glLinkProgram(prog);
  glDeleteShader(cs);
  const LightSweep w = plan_sweep(e, il);
  const Index3& n = e.dims;
  const std::int64_t stride[3] = {1, n[0], n[0] * n[1]};
  const auto nA = n[std::size_t(w.axis)], nB = n[std::size_t(w.axis_b)],
             nC = n[std::size_t(w.axis_c)];
  std::vector<std::array<float, 4>> ext(e.alpha.size());
  for (std::size_t i = 0; i < ext.size(); ++i)
    ext[i] = {e.colour[i][0], e.colour[i][1], e.colour[i][2], e.alpha[i]};
  GLuint buf[4];
  glCreateBuffers(4, buf);
  const auto vol_bytes = GLsizeiptr(ext.size() * 16), plane_bytes = GLsizeiptr(nB * nC * 16);
  glNamedBufferStorage(buf[0], vol_bytes, ext.data(), 0);
  glNamedBufferStorage(buf[1], vol_bytes, nullptr, GL_DYNAMIC_STORAGE_BIT);
  glNamedBufferStorage(buf[2], plane_bytes, nullptr, 0);
  glNamedBufferStorage(buf[3], plane_bytes, nullptr, 0);
  glUseProgram(prog);
  auto loc = [&](const char* name) { return glGetUniformLocation(prog, name); };
  glUniform3i(loc("u_stride"), GLint(stride[w.axis]), GLint(stride[w.axis_b]),
              GLint(stride[w.axis_c]));
  glUniform2i(loc("u_n"), GLint(nB), GLint(nC));
  glUniform2f(loc("u_offset"), w.offset[0], w.offset[1]);
  glUniform1f(loc("u_exponent"), w.exponent);
  glUniform1f(loc("u_chroma"), il.chroma);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 0, buf[0]);
  glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 1, buf[1]);
  glFinish();
  const auto t0 = std::chrono::steady_clock::now();
  for (std::int64_t s = 0; s < nA; ++s) {
    float occ[LightSweep::occ_ring * 2], sc[LightSweep::sc_ring * 2];
    for (int j = 0; j < LightSweep::occ_ring; ++j) {
      const auto t = w.tap(s, j, LightSweep::occ_ring, true);
      occ[2 * j] = t[0];
      occ[2 * j + 1] = t[1];
    }
    for (int j = 0; j < LightSweep::sc_ring; ++j) {
      const auto t = w.tap(s, j, LightSweep::sc_ring, false);
      sc[2 * j] = t[0];
      sc[2 * j + 1] = t[1];
    }
    glUniform2fv(loc("u_occ"), LightSweep::occ_ring, occ);
    glUniform2fv(loc("u_sc"), LightSweep::sc_ring, sc);
    glUniform1i(loc("u_plane"), GLint(w.descending ? nA - 1 - s : s));
    glUniform1i(loc("u_first"), s == 0 ? 1 : 0);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 2, buf[2 + (s + 1) % 2]);
    glBindBufferBase(GL_SHADER_STORAGE_BUFFER, 3, buf[2 + s % 2]);
    glDispatchCompute(GLuint((nB + 7) / 8), GLuint((nC + 7) / 8), 1);
    glMemoryBarrier(GL_SHADER_STORAGE_BARRIER_BIT);
  }
  glFinish();
  GpuResult r;
  r.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::vector<std::array<float, 4>> out(ext.size());
  glGetNamedBufferSubData(buf[1], 0, vol_bytes, out.data());
  for (std::size_t i = 0; i < out.size(); ++i)
    for (std::size_t c = 0; c < 4; ++c)
      r.max_diff = std::max(r.max_diff, double(std::abs(out[i][c] - cpu.rgba[i][c])));
  glDeleteBuffers(4, buf);
  glDeleteProgram(prog);
  return r;
}

void bench_one(const char* label, const Grid<float>& g, RenderSettings s) {
  // The CPU side on its own: the renderer's 16-bit texels, as set_volume makes them.
  const auto [mn, mx] = std::minmax_element(g.data.begin(), g.data.end());
  const float span = *mx > *mn ? *mx - *mn : 1.0f;
  std::vector<std::uint16_t> q(g.data.size());
  for (std::size_t i = 0; i < q.size(); ++i)
    q[i] = std::uint16_t(std::lround((g.data[i] - *mn) / span * 65535.0f));
  const QuantizedVolume qv{q, g.dims(), model_extent(g.geom), *mn, span};
  const int hw = int(std::max(1u, std::thread::hardware_concurrency()));
  for (float res : {0.5f, 1.0f}) {
    Illumination il = s.illumination;
    il.resolution = res;
    Extinction e;
    const double classify = median_ms([&] { e = classify_for_light(qv, s.tf, res); });
    const double one = median_ms([&] { propagate_light(e, il, 1); });
    const double all = median_ms([&] { propagate_light(e, il, hw); });
    std::printf("| %s | light volume %lldx%lldx%lld (%.2gx): classify | %.1f | |\n", label,
                static_cast<long long>(e.dims[0]), static_cast<long long>(e.dims[1]),
                static_cast<long long>(e.dims[2]), double(res), classify);
    std::printf("| %s | light volume (%.2gx): propagate, 1 thread / %d threads | %.1f / %.1f | |\n",
                label, double(res), hw, one, all);
    const LightVolume cpu = propagate_light(e, il, hw);
    std::vector<double> gpu;
    double diff = 0;
    for (int i = 0; i < kRuns; ++i) {
      const GpuResult gr = gpu_propagate(e, il, cpu);
      gpu.push_back(gr.ms);
      diff = std::max(diff, gr.max_diff);
    }
    std::printf(
        "| %s | light volume (%.2gx): propagate as a compute shader (max diff to CPU %.1e) | "
        "%.1f | |\n",
        label, double(res), diff, median(gpu));
  }
  Renderer r;
  r.set_volume(g);
  s.width = s.height = 512;
  s.illumination.mode = IlluminationMode::volumetric;
  r.render(s, false);  // JIT-compiles the program
  // The renderer's whole update (classification, propagation, upload): alternate the light
  // between two directions so that every frame recomputes.
  std::vector<double> update;
  for (int i = 0; i < kRuns; ++i) {
    RenderSettings t = s;
    t.illumination.direction[0] += i % 2 == 0 ? 0.2f : -0.2f;
    update.push_back(r.render(t, false).light_ms);
  }
  std::printf("| %s | renderer light volume update (0.5x, incl. upload) | %.1f | |\n", label,
              median(update));
  // Phong and volumetric frames interleaved along a camera orbit (the light volume stays
  // cached), so that a change of the machine's load hits both alike.
  RenderSettings ph = s, vo = s;
  ph.illumination.mode = IlluminationMode::phong;
  r.render(ph, false);
  r.render(vo, false);
  std::vector<double> phong_ms, vol_ms;
  const int before = r.light_volume_updates();
  for (int i = 0; i < kRuns; ++i) {
    ph.camera.azimuth_deg = vo.camera.azimuth_deg = s.camera.azimuth_deg + 5.0f * float(i);
    phong_ms.push_back(r.render(ph, false).render_ms);
    vol_ms.push_back(r.render(vo, false).render_ms);
  }
  if (r.light_volume_updates() != before) std::printf("(the camera orbit recomputed!)\n");
  const double phong = median(phong_ms), vol = median(vol_ms);
  std::printf("| %s | frame, Phong | %.0f | 1.00 |\n", label, phong);
  std::printf("| %s | frame, volumetric illumination (light volume cached) | %.0f | %.2f |\n",
              label, vol, vol / phong);
}

}  // namespace

constexpr const char* kUsage = R"(usage: strata_bench_illumination [SHARED_DATA_DIR]
The volumetric illumination's light volume update (1 thread and all, and the renderer's whole
update) and ms per 512x512 frame with Phong and with volumetric illumination, on the cranium
CT (default: ../shared/data). See docs/benchmarks.md.)";

int main(int argc, char** argv) {
  if (const int rc = strata::bench::start(argc, argv, kUsage); rc >= 0) return rc;
  const fs::path shared = argc > 1 ? fs::path(argv[1]) : fs::path(STRATA_SHARED_DATA);
  std::printf(
      "renderer: %s; %u hardware threads; 512x512, sample distance 0.5 voxel, median of %d\n\n",
      gl::Context::shared().renderer().c_str(), std::thread::hardware_concurrency(), kRuns);
  std::printf("| volume | what | ms | ratio to Phong |\n|---|---|---|---|\n");
  const fs::path cranium = shared / "cranium-ct/cranium.nhdr";
  if (fs::exists(cranium)) {
    const Grid<float> g = bench::read_float_grid(cranium);
    RenderSettings s;
    s.camera.azimuth_deg = -90;
    s.camera.elevation_deg = 10;
    // Fig. 9's classification: skin translucent, soft tissue fainter, bone opaque.
    s.tf.points = {{-400, {0.95f, 0.8f, 0.7f, 0}},
                   {-100, {0.95f, 0.8f, 0.7f, 0.5f}},
                   {100, {0.85f, 0.45f, 0.4f, 0.15f}},
                   {300, {0.85f, 0.45f, 0.4f, 0.15f}},
                   {500, {0.95f, 0.92f, 0.85f, 1}}};
    bench_one("cranium 256x256x108", g, s);
  } else {
    std::printf("(%s not found: a 128^3 sphere phantom instead)\n", cranium.c_str());
    RenderSettings s;
    s.tf.points = {{400, {0.9f, 0.85f, 0.8f, 0}}, {600, {0.9f, 0.85f, 0.8f, 1}}};
    bench_one("sphere 128^3", make_phantom(PhantomKind::sphere, {.size = 128}).volume, s);
  }
  return 0;
}
