// Strata's plain DVR against VTK 9.1's two volume mappers, side by side in one run: the same
// volume, transfer function, camera, image size (512 x 512) and sample distance (0.5 voxel),
// gradient shading with the same Phong coefficients and a headlight in all three.
//   vtkGPUVolumeRayCastMapper: GLSL ray casting (here on llvmpipe, through GLX);
//   vtkFixedPointVolumeRayCastMapper: VTK's CPU ray caster (space leaping, all cores).
// Debian's VTK is built for X11 only, so this runs under Xvfb:
//   xvfb-run -a -s "-screen 0 1280x1024x24 -noreset" build/release/bench/strata_bench_vtk
//   (arguments: [SHARED_DATA_DIR [IMAGE_DIR]])
// Strata renders in a child process through its own EGL context, VTK in this one through GLX
// (libglvnd refuses a GLX context on a thread that has had an EGL one current).  With IMAGE_DIR it
// writes the last frame of each (PNG), to check that the three show the same thing.
#include <sys/wait.h>
#include <unistd.h>
#include <vtkCamera.h>
#include <vtkColorTransferFunction.h>
#include <vtkFixedPointVolumeRayCastMapper.h>
#include <vtkFloatArray.h>
#include <vtkGPUVolumeRayCastMapper.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPNGWriter.h>
#include <vtkPiecewiseFunction.h>
#include <vtkPointData.h>
#include <vtkRenderWindow.h>
#include <vtkRenderer.h>
#include <vtkVersion.h>
#include <vtkVolume.h>
#include <vtkVolumeProperty.h>
#include <vtkWindowToImageFilter.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <numbers>
#include <string>
#include <thread>
#include <vector>

#include "../bench_util.h"
#include "strata/render/image.h"
#include "strata/render/renderer.h"
#include "strata/volume/io.h"
#include "strata/volume/phantom.h"

using namespace strata;
using namespace strata::render;
namespace fs = std::filesystem;

namespace {

constexpr int kSize = 512, kFrames = 5;
constexpr float kSampleVoxels = 0.5f;

struct Case {
  std::string label;
  Grid<float> volume;
  RenderSettings s;  // camera, transfer function, light
};

double median(std::vector<double> t) {
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

double strata_ms_here(const Case& c, const fs::path& image) {
  Renderer r;
  r.set_volume(c.volume);
  RenderSettings s = c.s;
  s.width = s.height = kSize;
  s.sample_distance = kSampleVoxels;
  r.render(s, false);  // compiles the shader
  std::vector<double> t;
  Frame f;
  for (int i = 0; i < kFrames; ++i) {
    f = r.render(s, false);
    t.push_back(f.render_ms);
  }
  if (!image.empty()) write_png(image, f.color);
  return median(t);
}

/// strata_ms_here in a child process; NaN if it failed.
double strata_ms(const Case& c, const fs::path& image) {
  int fd[2];
  if (pipe(fd) != 0) return std::nan("");
  const pid_t pid = fork();
  if (pid == 0) {
    close(fd[0]);
    double ms = std::nan("");
    try {
      ms = strata_ms_here(c, image);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "strata_bench_vtk: %s\n", e.what());
    }
    const bool ok = write(fd[1], &ms, sizeof ms) == ssize_t(sizeof ms);
    _exit(ok ? 0 : 1);
  }
  close(fd[1]);
  double ms = std::nan("");
  if (pid < 0 || read(fd[0], &ms, sizeof ms) != ssize_t(sizeof ms)) ms = std::nan("");
  close(fd[0]);
  if (pid > 0) waitpid(pid, nullptr, 0);
  return ms;
}

enum class Mapper { gpu, fixed_point };

double vtk_ms(const Case& c, Mapper which, const fs::path& image) {
  const Geometry& g = c.volume.geom;
  vtkNew<vtkImageData> data;
  data->SetDimensions(int(g.dims[0]), int(g.dims[1]), int(g.dims[2]));
  data->SetSpacing(g.spacing[0], g.spacing[1], g.spacing[2]);
  data->SetOrigin(0, 0, 0);
  vtkNew<vtkFloatArray> scalars;
  scalars->SetNumberOfTuples(vtkIdType(c.volume.data.size()));
  std::copy(c.volume.data.begin(), c.volume.data.end(), scalars->GetPointer(0));
  data->GetPointData()->SetScalars(scalars);

  vtkNew<vtkColorTransferFunction> color;
  vtkNew<vtkPiecewiseFunction> opacity;
  for (const auto& p : c.s.tf.points) {
    color->AddRGBPoint(p.value, p.rgba[0], p.rgba[1], p.rgba[2]);
    opacity->AddPoint(p.value, p.rgba[3]);
  }
  vtkNew<vtkVolumeProperty> prop;
  prop->SetColor(color);
  prop->SetScalarOpacity(opacity);
  // Strata's opacities are per voxel length of ray.
  prop->SetScalarOpacityUnitDistance(std::min({g.spacing[0], g.spacing[1], g.spacing[2]}));
  prop->SetInterpolationTypeToLinear();
  prop->ShadeOn();
  prop->SetAmbient(c.s.light.ambient);
  prop->SetDiffuse(c.s.light.diffuse);
  prop->SetSpecular(c.s.light.specular);
  prop->SetSpecularPower(c.s.light.shininess);

  // Strata's sample distance is in voxels of the longest axis.
  const double longest_voxel = std::max({g.spacing[0], g.spacing[1], g.spacing[2]});
  vtkNew<vtkGPUVolumeRayCastMapper> gpu;
  vtkNew<vtkFixedPointVolumeRayCastMapper> cpu;
  vtkVolumeMapper* mapper = nullptr;
  if (which == Mapper::gpu) {
    gpu->SetAutoAdjustSampleDistances(0);
    gpu->SetSampleDistance(float(kSampleVoxels * longest_voxel));
    gpu->SetUseJittering(1);
    mapper = gpu;
  } else {
    cpu->SetAutoAdjustSampleDistances(0);
    cpu->SetSampleDistance(float(kSampleVoxels * longest_voxel));
    cpu->SetInteractiveSampleDistance(float(kSampleVoxels * longest_voxel));
    cpu->SetImageSampleDistance(1);
    cpu->SetNumberOfThreads(int(std::max(1u, std::thread::hardware_concurrency())));
    mapper = cpu;
  }
  mapper->SetInputData(data);
  vtkNew<vtkVolume> volume;
  volume->SetMapper(mapper);
  volume->SetProperty(prop);

  vtkNew<vtkRenderer> ren;
  ren->AddVolume(volume);
  ren->SetBackground(c.s.background[0], c.s.background[1], c.s.background[2]);
  // Strata's orbit camera: the box centre, distance in units of the longest side, z up.
  double centre[3], longest = 0;
  for (int a = 0; a < 3; ++a) {
    const double side = double(g.dims[a]) * g.spacing[a];
    centre[a] = 0.5 * double(g.dims[a] - 1) * g.spacing[a];
    longest = std::max(longest, side);
  }
  const Camera& cam = c.s.camera;
  const double az = cam.azimuth_deg * std::numbers::pi / 180,
               el = cam.elevation_deg * std::numbers::pi / 180, d = cam.distance * longest;
  vtkCamera* vc = ren->GetActiveCamera();
  vc->SetFocalPoint(centre);
  vc->SetPosition(centre[0] + d * std::cos(el) * std::cos(az),
                  centre[1] + d * std::cos(el) * std::sin(az), centre[2] + d * std::sin(el));
  vc->SetViewUp(0, 0, 1);
  vc->SetViewAngle(cam.fov_deg);
  ren->ResetCameraClippingRange();

  vtkNew<vtkRenderWindow> win;
  win->SetOffScreenRendering(1);
  win->SetSize(kSize, kSize);
  win->AddRenderer(ren);
  win->Render();  // uploads the volume, compiles the shader
  win->WaitForCompletion();
  std::vector<double> t;
  for (int i = 0; i < kFrames; ++i) {
    // A new camera angle each frame, as an interactive orbit: no cached image.
    vc->Azimuth(0.5);
    const auto t0 = std::chrono::steady_clock::now();
    win->Render();
    win->WaitForCompletion();
    t.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  if (!image.empty()) {
    vtkNew<vtkWindowToImageFilter> grab;
    grab->SetInput(win);
    grab->ReadFrontBufferOff();
    vtkNew<vtkPNGWriter> png;
    png->SetFileName(image.c_str());
    png->SetInputConnection(grab->GetOutputPort());
    png->Write();
  }
  return median(t);
}

}  // namespace

int main(int argc, char** argv) {
  const fs::path shared = argc > 1 ? fs::path(argv[1]) : fs::path(STRATA_SHARED_DATA);
  const fs::path images = argc > 2 ? fs::path(argv[2]) : fs::path();
  if (!images.empty()) fs::create_directories(images);
  if (!std::getenv("DISPLAY")) {
    std::fprintf(stderr,
                 "strata_bench_vtk: no X display (DISPLAY is not set); Debian's VTK renders only "
                 "through X11: run it under xvfb-run -a -s \"-screen 0 1280x1024x24 -noreset\"\n");
    return 2;
  }
  std::vector<Case> cases;
  {
    Case c;
    c.label = "sphere 128^3";
    c.volume = make_phantom(PhantomKind::sphere, PhantomOptions{.size = 128}).volume;
    c.s.tf.points = {{400, {0.9f, 0.85f, 0.8f, 0}}, {600, {0.9f, 0.85f, 0.8f, 1}}};
    cases.push_back(std::move(c));
  }
  const fs::path cranium = shared / "cranium-ct/cranium.nhdr";
  if (fs::exists(cranium)) {
    Case c;
    c.label = "cranium 256x256x108";
    c.volume = bench::read_float_grid(cranium);
    c.s.camera.azimuth_deg = -90;
    c.s.camera.elevation_deg = 10;
    c.s.tf.points = {{-300, {0.9f, 0.75f, 0.65f, 0}}, {-100, {0.9f, 0.75f, 0.65f, 1}}};
    cases.push_back(std::move(c));
  }
  std::printf(
      "VTK %s; %dx%d, sample distance %.1f voxel, gradient shading, median of %d frames\n\n",
      vtkVersion::GetVTKVersion(), kSize, kSize, double(kSampleVoxels), kFrames);
  std::printf(
      "| volume | Strata plain DVR ms | vtkGPUVolumeRayCastMapper ms | "
      "vtkFixedPointVolumeRayCastMapper ms | Strata / fastest VTK |\n|---|---|---|---|---|\n");
  for (const Case& c : cases) {
    const std::string stem = c.label.substr(0, c.label.find(' '));
    auto png = [&](const char* who) {
      return images.empty() ? fs::path() : images / (stem + "-" + who + ".png");
    };
    const double ours = strata_ms(c, png("strata"));
    const double gpu = vtk_ms(c, Mapper::gpu, png("vtk-gpu"));
    const double cpu = vtk_ms(c, Mapper::fixed_point, png("vtk-fixedpoint"));
    std::printf("| %s | %.0f | %.0f | %.0f | %.2f |\n", c.label.c_str(), ours, gpu, cpu,
                ours / std::min(gpu, cpu));
    std::fflush(stdout);
  }
  return 0;
}
