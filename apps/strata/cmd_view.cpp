// strata view SCENE.json: the interactive viewer (GLFW window, Dear ImGui panels).  The frames come
// from the same headless ray caster as `strata render` (EGL, its own context); the window's
// context only shows them and draws the UI, so the two contexts are made current in turn.
// Orbit (right drag, or left drag with the orbit tool), pan (middle drag), zoom (wheel); panels
// for the camera, the transfer function, the texture layers, the light and the paint tools
// (cutaway, brush, label; paint.h) with undo; save (Ctrl+S) and autosave.  --script runs scripted
// events (the smoke test under Xvfb; the commands are listed in docs/render.md).
#define GLFW_INCLUDE_NONE  // glad declares the GL API
#include <EGL/egl.h>
#include <GLFW/glfw3.h>
#include <backends/imgui_impl_glfw.h>
#include <backends/imgui_impl_opengl3.h>
#include <glad/gl.h>
#include <imgui.h>
#include <imgui_stdlib.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <numbers>
#include <optional>
#include <regex>
#include <sstream>

#include "commands.h"
#include "strata/render/cpu_sampler.h"
#include "strata/render/paint.h"
#include "strata/render/renderer.h"
#include "strata/render/scene.h"
#include "strata/render/textures.h"
#include "strata/util/error.h"

namespace strata::cli {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct ViewArgs {
  std::string scene, script, save_as, window;
  int width = 1024, height = 768;
  float render_scale = 0.5f;
  double autosave = 30;
};

enum class Tool { orbit, cutaway, brush, label };

/// One scripted event per line: "frames N", "tool T", "radius R", "color R G B A", "alpha A",
/// "layer L|auto", "depth D", "text_size S", "stroke X Y X Y ...", "label X Y TEXT", "orbit DAZ
/// DEL", "zoom F", "undo", "save [PATH]", "screenshot PATH", "quit".  Pixels are the rendered
/// image's (window pixels times --render-scale).
struct ScriptLine {
  int number = 0;
  std::vector<std::string> words;
  std::string rest;  ///< after the first two numbers (label text)
};

std::vector<ScriptLine> read_script(const fs::path& p) {
  std::ifstream in(p);
  if (!in) throw InputError(p.string(), "cannot open script");
  std::vector<ScriptLine> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    std::istringstream ss(line);
    ScriptLine l;
    l.number = n;
    for (std::string w; ss >> w;) l.words.push_back(w);
    if (l.words.empty() || l.words[0][0] == '#') continue;
    if (l.words[0] == "label") {
      std::istringstream t(line);
      std::string cmd, x, y;
      t >> cmd >> x >> y;
      std::getline(t >> std::ws, l.rest);
    }
    out.push_back(std::move(l));
  }
  return out;
}

/// The EGL context of the renderer and the window's GLX context may not be current together
/// (GLVND: one window-system API per thread at a time).
void release_egl() {
  const EGLDisplay d = eglGetCurrentDisplay();
  if (d != EGL_NO_DISPLAY) eglMakeCurrent(d, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
}

class Viewer {
 public:
  Viewer(const ViewArgs& a) : args_(a) {
    scene_ = render::load_scene(a.scene);
    save_path_ = a.save_as.empty() ? fs::path(a.scene) : fs::path(a.save_as);
    // Autosaves never rewrite the scene the user opened (a hand-written file, its keys in the
    // user's order): they go beside it, unless --save-as names where to write.  An autosave
    // opened to go on from it is the viewer's own file: its autosaves go to it, not to
    // NAME.autosave.autosave.json.
    const std::string opened = fs::path(a.scene).filename().string();
    const std::string suffix = ".autosave.json";
    const bool opened_autosave =
        opened.size() > suffix.size() &&
        opened.compare(opened.size() - suffix.size(), suffix.size(), suffix) == 0;
    autosave_path_ = !a.save_as.empty() ? fs::path(a.save_as)
                     : opened_autosave  ? fs::path(a.scene)
                                        : fs::path(a.scene).replace_extension(suffix);
    // An autosave opened to save elsewhere (--save-as SCENE, as the notice below advises): its
    // changes are not in SCENE yet, so they count as unsaved (quit autosaves them there).
    recovering_ = opened_autosave && !a.save_as.empty();
    // The changes of a session that ended without a save: said, with how to go on from them.
    std::error_code ec;
    if (autosave_path_ != fs::path(a.scene) && fs::exists(autosave_path_, ec) &&
        fs::last_write_time(autosave_path_, ec) >= fs::last_write_time(a.scene, ec) && !ec)
      std::cout << "view: " << autosave_path_.string() << " holds changes autosaved after "
                << a.scene << " was last saved; strata view " << autosave_path_.string()
                << " --save-as " << a.scene << " goes on from them (its quit or Ctrl+S writes "
                << a.scene << ")\n";
    // Every built-in texture is offered for every layer: append those the scene lacks.
    for (const auto name : render::procedural_texture_names()) {
      const render::TextureSource src{std::string(name), {}};
      if (std::find(scene_.textures.begin(), scene_.textures.end(), src) == scene_.textures.end())
        scene_.textures.push_back(src);
    }
    data_ = render::load_scene_data(scene_);
    for (const std::string& w : data_.warnings)
      std::cerr << "warning: " << a.scene << ": " << w << "\n";
    render::orient_for_display(data_, scene_);
    render::frame_camera(scene_, data_.volume);
    s_ = scene_.settings;
    drawn_ = s_;
    r_.set_volume(data_.volume);
    if (data_.uvw) r_.set_uvw(*data_.uvw);
    r_.set_textures(data_.textures, scene_.texture_size);
    r_.set_tam(render::hatching_tam(256));
    paint_ = base_paint_ = data_.paint;
    // The scene's operations, each an undo step, kept with their views: a save writes them
    // back as operations (the camera may have moved by then), so that they stay editable.
    std::vector<render::PaintOp> loaded = scene_.paint;
    const render::PaintView scene_view{scene_.settings.camera, scene_.settings.width,
                                       scene_.settings.height};
    for (auto& op : loaded)
      if (!op.view) op.view = scene_view;
    try {
      for (const std::string& w :
           render::apply_paint(paint_, r_, scene_.settings, loaded, [&](std::size_t i) {
             push_undo();
             ops_.push_back(loaded[i]);
           }))
        std::cerr << "warning: " << a.scene << ": " << w << "\n";
    } catch (const InputError& e) {
      throw InputError(a.scene, e.subject() + ": " + e.reason());  // as strata render says it
    }
    // The scene's own paint operations baked into the overlays change nothing the file says:
    // opening and closing it leaves no autosave behind.
    upload_paint();
    if (!a.script.empty()) script_ = read_script(a.script);
    // The first frame lays the image out without the docked panel (ImGui sizes it then): a
    // script starts once the layout holds, so that its coordinates mean one image.
    if (!script_.empty()) wait_frames_ = 2;
    unsaved_ = edited_ = recovering_;
    release_egl();

    if (!glfwInit())
      throw InputError("view", "cannot open a window (no display? run under xvfb-run -a)");
    glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, 3);
    glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, 3);
    glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
    glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
    win_ =
        glfwCreateWindow(a.width, a.height, ("strata view " + a.scene).c_str(), nullptr, nullptr);
    if (!win_) {
      glfwTerminate();
      throw InputError("view", "cannot create an OpenGL 3.3 core window");
    }
    glfwMakeContextCurrent(win_);
    glfwSwapInterval(script_.empty() ? 1 : 0);
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini in the user's folder
    ImGui_ImplGlfw_InitForOpenGL(win_, true);
    ImGui_ImplOpenGL3_Init("#version 330");
    glGenTextures(1, &tex_);
    glBindTexture(GL_TEXTURE_2D, tex_);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    last_save_ = Clock::now();
  }

  ~Viewer() {
    if (!win_) return;
    glfwMakeContextCurrent(win_);
    glDeleteTextures(1, &tex_);
    ImGui_ImplOpenGL3_Shutdown();
    ImGui_ImplGlfw_Shutdown();
    ImGui::DestroyContext();
    glfwDestroyWindow(win_);
    glfwTerminate();
  }

  int run() {
    while (!quit_ && !glfwWindowShouldClose(win_)) {
      glfwPollEvents();
      frame();
      if (!script_.empty() || wait_frames_ > 0) step_script();
      if (unsaved_ && args_.autosave > 0 &&
          std::chrono::duration<double>(Clock::now() - last_change_).count() > args_.autosave)
        save(autosave_path_);
    }
    if (unsaved_ && args_.autosave > 0) save(autosave_path_);  // nothing lost on quit
    if (unsaved_ && args_.autosave <= 0)
      std::cerr << "view: quit with unsaved changes, not saved (--autosave 0; Ctrl+S or the "
                   "script's save writes them)\n";
    if (autosaved_ && autosave_path_ != save_path_)
      std::cout << "view: the changes since the last save are in " << autosave_path_.string()
                << " (Ctrl+S or the script's save writes " << save_path_.string() << ")\n";
    std::cout << "view: " << frames_ << " frames\n";
    return 0;
  }

 private:
  // --- rendering -------------------------------------------------------------------------

  void upload_paint() {
    const std::vector<render::Image> imgs = render::paint_array(paint_, s_.layers);
    if (!imgs.empty()) r_.set_paint(imgs, paint_.size);
  }

  /// The window's part the rendered image fills (window coordinates): beside the panel when
  /// the panel is open along the window's left edge and leaves a view at least as wide as
  /// itself, else the whole window (a small window, the panel moved or collapsed to its title
  /// bar: then it floats over the image).
  void view_rect(ImVec2& pos, ImVec2& size) const {
    const ImVec2 window = ImGui::GetIO().DisplaySize;
    const float right = panel_pos_.x + panel_size_.x;
    const bool beside = panel_pos_.x < 24 && panel_size_.y > 0.5f * window.y &&
                        window.x - right >= std::max(panel_size_.x, 240.0f);
    pos = ImVec2(beside ? right : 0, 0);
    size = ImVec2(std::max(1.0f, window.x - pos.x), std::max(1.0f, window.y));
  }

  /// `s` as the view draws it: a view narrower than the scene's picture (the panel beside it,
  /// a tall window) widens the field of view so that it shows the picture's whole width, which
  /// the scene's camera frames.  The settings edited and saved keep the scene's field of view.
  /// The transfer function's points in order of value.  While a point's value is being typed
  /// or dragged the panel keeps the points in their places (re-sorting on every keystroke
  /// moved the rest of the typing into another point: "1600" typed over 600 gave points 1 and
  /// 1600); frames and saves use them sorted.
  static render::RenderSettings sorted_tf(render::RenderSettings s) {
    std::stable_sort(s.tf.points.begin(), s.tf.points.end(),
                     [](const auto& a, const auto& b) { return a.value < b.value; });
    return s;
  }

  render::RenderSettings shown(render::RenderSettings s) const {
    const float view = float(s.width) / float(s.height);
    const float own = float(scene_.settings.width) / float(std::max(1, scene_.settings.height));
    if (view >= own) return s;
    const float k = own / view;
    s.camera.ortho_height *= k;
    const float half = 0.5f * s.camera.fov_deg * float(std::numbers::pi / 180);
    s.camera.fov_deg =
        std::min(170.0f, 2 * std::atan(std::tan(half) * k) * float(180 / std::numbers::pi));
    return s;
  }

  void render_frame() {
    // A new view (not only new paint): the layer-picking frame is stale.
    if (view_changed_ || frame_.first_hit.rgba.empty()) ++view_generation_;
    view_changed_ = false;
    int fw = 0, fh = 0;
    glfwGetFramebufferSize(win_, &fw, &fh);
    // Framebuffer pixels per window pixel (2 on a HiDPI screen).
    const ImVec2 window = ImGui::GetIO().DisplaySize;
    const float scale = window.x > 0 ? float(fw) / window.x : 1.0f;
    ImVec2 pos, size;
    view_rect(pos, size);
    drawn_view_ = size;
    s_.width = std::max(16, int(size.x * scale * args_.render_scale));
    s_.height = std::max(16, int(float(fh) * args_.render_scale));
    glfwMakeContextCurrent(nullptr);
    if (paint_changed_) upload_paint();
    paint_changed_ = false;
    // The picking attachments only while a paint tool is active: orbiting frames are only looked
    // at (render(s, false) saves about a sixth of a frame on llvmpipe).
    try {
      frame_ = r_.render(shown(sorted_tf(s_)), tool_ != Tool::orbit || want_picks_);
      frame_view_ = render::PaintView{shown(s_).camera, s_.width, s_.height};
      drawn_ = s_;
    } catch (const InputError& e) {
      // A choice the panels offer that the renderer refuses (a layer's texture index whose
      // w_textures run past the last texture): said in the status line, the last settings that
      // drew are kept, and the session goes on.
      status_ = e.what();
      const int w = s_.width, h = s_.height;
      s_ = drawn_;
      s_.width = w;
      s_.height = h;
      frame_ = r_.render(shown(sorted_tf(s_)), tool_ != Tool::orbit || want_picks_);
    }
    if (frame_.bake_ms > 0) last_bake_ms_ = frame_.bake_ms;
    release_egl();
    glfwMakeContextCurrent(win_);
    glBindTexture(GL_TEXTURE_2D, tex_);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, s_.width, s_.height, 0, GL_RGBA, GL_UNSIGNED_BYTE,
                 frame_.color.rgba.data());
    dirty_ = false;
  }

  void frame() {
    ImGui_ImplOpenGL3_NewFrame();
    ImGui_ImplGlfw_NewFrame();
    ImGui::NewFrame();
    ImVec2 pos, size;
    view_rect(pos, size);
    // The view's size follows the window and the panel (opened, collapsed, resized).
    if (size.x != drawn_view_.x || size.y != drawn_view_.y) dirty_ = view_changed_ = true;
    if (dirty_ || paint_changed_) render_frame();
    ImGui::GetBackgroundDrawList()->AddImage(ImTextureID(std::intptr_t(tex_)), pos,
                                             ImVec2(pos.x + size.x, pos.y + size.y));
    panels();
    mouse();
    ImGui::Render();
    int fw = 0, fh = 0;
    glfwGetFramebufferSize(win_, &fw, &fh);
    glViewport(0, 0, fw, fh);
    glClearColor(0, 0, 0, 1);
    glClear(GL_COLOR_BUFFER_BIT);
    ImGui_ImplOpenGL3_RenderDrawData(ImGui::GetDrawData());
    if (!screenshot_.empty()) {
      write_screenshot(screenshot_, fw, fh);
      screenshot_.clear();
    }
    glfwSwapBuffers(win_);
    ++frames_;
  }

  void write_screenshot(const fs::path& p, int w, int h) {
    render::Image img{w, h, std::vector<std::uint8_t>(std::size_t(w) * std::size_t(h) * 4)};
    std::vector<std::uint8_t> buf(img.rgba.size());
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadBuffer(GL_BACK);
    glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, buf.data());
    const std::size_t row = std::size_t(w) * 4;
    for (int y = 0; y < h; ++y)
      std::copy_n(buf.begin() + std::ptrdiff_t(std::size_t(h - 1 - y) * row), row,
                  img.rgba.begin() + std::ptrdiff_t(std::size_t(y) * row));
    for (std::size_t i = 3; i < img.rgba.size(); i += 4) img.rgba[i] = 255;
    render::write_png(p, img);
    std::cout << "view: screenshot " << p.string() << "\n";
  }

  // --- editing ---------------------------------------------------------------------------

  /// `view`: what the frame shows changed (camera, size, settings), not only the paint; a
  /// deeper layer's picking frame is stale then (paint()).
  void changed(bool view = true) {
    if (view) end_stroke();
    dirty_ = true;
    view_changed_ = view_changed_ || view;
    unsaved_ = edited_ = true;
    last_change_ = Clock::now();
  }

  void push_undo() {
    undo_.push_back(paint_);
    undo_ops_.push_back(ops_.size());
    if (undo_.size() > 32) undo_.erase(undo_.begin()), undo_ops_.erase(undo_ops_.begin());
  }

  void undo() {
    if (undo_.empty()) return;
    stroke_.reset();
    paint_ = std::move(undo_.back());
    undo_.pop_back();
    ops_.resize(std::min(ops_.size(), undo_ops_.back()));
    undo_ops_.pop_back();
    paint_changed_ = true;
    changed(false);
  }

  /// A stroke segment or a label with the current tool, picked in the frame on screen.
  void paint(render::PaintOp op) {
    op.layer = op_.layer;
    op.radius = op_.radius;
    op.color = op_.color;
    op.alpha = op_.alpha;
    op.depth = op_.depth;
    op.bevel = op_.bevel;
    op.text_size = op_.text_size;
    // Within what a scene's "paint" accepts (the panel's sliders take typed values past their
    // ends), since the operation is saved as one.
    op.radius = std::clamp(op.radius, 0.5f, 4096.0f);
    op.text_size = std::clamp(op.text_size, 4.0f, 512.0f);
    op.alpha = std::clamp(op.alpha, 0.0f, 1.0f);
    op.depth = std::clamp(op.depth, 0, 64);
    op.bevel = std::clamp(op.bevel, 0.0f, 1.0f);
    for (float& c : op.color) c = std::clamp(c, 0.0f, 1.0f);
    if (frame_.first_hit.rgba.empty()) render_frame();  // the tool was just chosen: pickable frame
    paint_op(std::move(op), std::nullopt);
  }

  /// Applies `op` as it is, picked in the frame on screen (or its layer's), and keeps it for
  /// the save with the view of that frame, which is what replaying it needs; `view`, when
  /// given, must be that frame's view (a stroke repainted whole keeps its own).
  void paint_op(render::PaintOp op, const std::optional<render::PaintView>& view) {
    if (status_.rfind("warning: ", 0) == 0) status_.clear();  // an earlier stroke's, not this one's
    const render::Frame& picks = picks_for(op.layer);
    op.view = view ? *view : &picks == &layer_frame_ ? layer_view_ : frame_view_;
    bool painted = true;
    for (const std::string& w : render::apply_paint(paint_, s_, picks, op, &painted)) {
      status_ = "warning: " + w;
      if (!args_.script.empty()) std::cerr << "warning: " << w << "\n";  // a script run's log
    }
    last_op_ = op;
    // A stroke that painted nothing (off the object) is not kept: replaying it would only warn.
    if (painted) ops_.push_back(std::move(op));
    paint_changed_ = true;
    changed(false);
  }

  /// A mouse stroke is painted segment by segment as it is drawn; on release it is painted
  /// again whole from the paint before it, as one operation, so that what the scene replays
  /// from its saved operations is what the window showed (a brush's segments overlap at their
  /// joints, where the whole polyline blends once).
  /// Before anything moves the view (orbit, pan, zoom with the button still down), so that the
  /// frame it picks from is still the one its segments were picked in.
  void end_stroke() {
    if (!stroke_) return;
    render::PaintOp op = std::move(*stroke_);
    stroke_.reset();
    if (undo_.empty()) return;
    paint_ = undo_.back();
    ops_.resize(undo_ops_.back());
    const std::optional<render::PaintView> view = op.view;
    paint_op(std::move(op), view);
  }

  /// The frame a paint operation on `layer` picks from: the one on screen, or for a deeper
  /// layer its own (paint.h, layer_picking), rendered once per view and layer, not per stroke
  /// segment.  Outside an ImGui frame only (it renders).
  const render::Frame& picks_for(int layer) {
    const auto t = render::layer_picking(s_, layer);
    if (!t) return frame_;
    if (layer_frame_view_ != view_generation_ || layer_frame_layer_ != layer) {
      glfwMakeContextCurrent(nullptr);
      try {
        layer_frame_ = r_.render(shown(sorted_tf(*t)), true);
        layer_view_ = render::PaintView{shown(*t).camera, t->width, t->height};
      } catch (...) {
        release_egl();
        glfwMakeContextCurrent(win_);
        throw;
      }
      release_egl();
      glfwMakeContextCurrent(win_);
      layer_frame_view_ = view_generation_;
      layer_frame_layer_ = layer;
    }
    return layer_frame_;
  }

  /// The layer frame when it is current for this view and the tool's layer, else the frame on
  /// screen: what the panel can show without rendering inside the ImGui frame.
  const render::Frame& current_picks() const {
    return render::layer_picking(s_, op_.layer) && layer_frame_view_ == view_generation_ &&
                   layer_frame_layer_ == op_.layer
               ? layer_frame_
               : frame_;
  }

  /// The pick at image position (x, y) in `f`, as the panel and the script's pick command say
  /// it.
  static std::string pick_text(const render::Frame& f, float x, float y) {
    const render::Pick k = render::pick_at(f, int(std::floor(x)), int(std::floor(y)));
    if (!k.hit) return "no parametrized surface";
    char buf[96];
    std::snprintf(buf, sizeof buf, "u %.3f, v %.3f, w %.3f, texture layer %d", k.uvw[0], k.uvw[1],
                  k.uvw[2], k.layer);
    return buf;
  }

  void stroke(const std::vector<std::array<float, 2>>& pl) {
    render::PaintOp op;
    op.kind = tool_ == Tool::cutaway ? render::PaintKind::cutaway : render::PaintKind::brush;
    op.polyline = pl;
    paint(op);
  }

  void label(float x, float y, const std::string& text) {
    render::PaintOp op;
    op.kind = render::PaintKind::label;
    op.at = {x, y};
    op.text = text;
    paint(op);
  }

  void save(const fs::path& p) {
    end_stroke();  // a save during a held drag keeps the stroke whole, as one operation
    render::RenderSettings saved = sorted_tf(s_);  // the window's size is not the scene's
    saved.width = scene_.settings.width;
    saved.height = scene_.settings.height;
    render::save_scene(p, scene_, saved, base_paint_, &ops_);
    unsaved_ = false;
    autosaved_ = p == autosave_path_ && p != save_path_;
    if (!autosaved_) edited_ = false;
    last_save_ = Clock::now();
    std::cout << "view: saved " << p.string() << "\n";
  }

  void orbit(float daz, float del) {
    s_.camera.azimuth_deg -= daz;
    s_.camera.elevation_deg = std::clamp(s_.camera.elevation_deg + del, -89.0f, 89.0f);
    changed();
  }

  // --- input -----------------------------------------------------------------------------

  std::array<float, 2> to_image(ImVec2 m) const {
    ImVec2 pos, size;
    view_rect(pos, size);
    return {(m.x - pos.x) / size.x * float(s_.width), (m.y - pos.y) / size.y * float(s_.height)};
  }

  void mouse() {
    ImGuiIO& io = ImGui::GetIO();
    // A stroke ends where the button is let go, over the panel too.
    if (stroke_ && !ImGui::IsMouseDown(ImGuiMouseButton_Left)) end_stroke();
    if (io.WantCaptureMouse) return;
    const ImVec2 d = io.MouseDelta;
    if (io.MouseWheel != 0) {
      s_.camera.distance =
          std::clamp(s_.camera.distance * std::pow(0.9f, io.MouseWheel), 0.2f, 50.0f);
      changed();
    }
    const bool painting = tool_ == Tool::cutaway || tool_ == Tool::brush;
    if (ImGui::IsMouseDragging(ImGuiMouseButton_Right) ||
        (tool_ == Tool::orbit && ImGui::IsMouseDragging(ImGuiMouseButton_Left)))
      if (d.x != 0 || d.y != 0) orbit(0.4f * d.x, 0.4f * d.y);
    if (ImGui::IsMouseDragging(ImGuiMouseButton_Middle) && (d.x != 0 || d.y != 0)) {
      // The picture's height in model units at the target, as the view draws it.
      const render::Camera c = shown(s_).camera;
      const float h = c.ortho ? c.ortho_height
                              : 2 * c.distance * std::tan(0.5f * c.fov_deg * 3.14159265f / 180);
      const float k = h / std::max(1.0f, io.DisplaySize.y);
      const render::CameraBasis b = render::camera_basis(s_.camera);
      for (int a = 0; a < 3; ++a) s_.camera.target[a] += k * (-d.x * b.right[a] + d.y * b.up[a]);
      changed();
    }
    if (painting && ImGui::IsMouseClicked(ImGuiMouseButton_Left)) {
      end_stroke();
      push_undo();
      last_ = to_image(io.MousePos);
      stroke({last_});
      stroke_ = last_op_;
    } else if (painting && stroke_ && ImGui::IsMouseDown(ImGuiMouseButton_Left) &&
               (d.x != 0 || d.y != 0)) {
      const auto p = to_image(io.MousePos);
      stroke({last_, p});
      stroke_->polyline.push_back(p);
      last_ = p;
    }
    if (tool_ == Tool::label && ImGui::IsMouseClicked(ImGuiMouseButton_Left)) {
      const auto p = to_image(io.MousePos);
      push_undo();
      try {
        label(p[0], p[1], text_);
      } catch (const InputError& e) {
        undo_.pop_back();
        undo_ops_.pop_back();
        status_ = e.what();
      }
    }
    if (io.KeyCtrl && ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Z))) undo();
    if (io.KeyCtrl && ImGui::IsKeyPressed('S')) save(save_path_);
  }

  // --- panels ----------------------------------------------------------------------------

  void panels() {
    // Along the window's left edge, as tall as the window: the image fills the rest of it
    // (view_rect).  Collapsing it (its title bar's arrow) gives the image the whole window.
    const ImVec2 window = ImGui::GetIO().DisplaySize;
    ImGui::SetNextWindowPos(ImVec2(0, 0), ImGuiCond_FirstUseEver);
    ImGui::SetNextWindowSize(ImVec2(std::min(300.0f, 0.4f * window.x), window.y),
                             ImGuiCond_FirstUseEver);
    ImGui::Begin("Strata");
    panel_pos_ = ImGui::GetWindowPos();
    panel_size_ = ImGui::GetWindowSize();
    // Labels a third of the panel wide, so that "depth (w layers)" is not cut.
    ImGui::PushItemWidth(-0.4f * ImGui::GetWindowWidth());
    ImGui::Text("%dx%d, %.0f ms/frame%s", s_.width, s_.height, frame_.render_ms,
                edited_ ? (autosaved_ ? ", autosaved" : ", unsaved") : "");
    if (s_.displacement_mode == render::DisplacementMode::baked && last_bake_ms_ > 0)
      ImGui::Text("displacement baked in %.0f ms", last_bake_ms_);
    if (ImGui::Button("Save")) save(save_path_);
    ImGui::SameLine();
    if (ImGui::Button("Undo")) undo();
    ImGui::SameLine();
    ImGui::Text("(%zu)", undo_.size());
    if (!status_.empty()) ImGui::TextWrapped("%s", status_.c_str());
    // What the paint tools would pick under the mouse: where a label or a stroke would land.
    if (tool_ != Tool::orbit && !frame_.first_hit.rgba.empty()) {
      const auto p = to_image(ImGui::GetIO().MousePos);
      ImGui::TextWrapped("under the mouse: %s", pick_text(current_picks(), p[0], p[1]).c_str());
    }
    if (ImGui::CollapsingHeader("Paint", ImGuiTreeNodeFlags_DefaultOpen)) paint_panel();
    if (ImGui::CollapsingHeader("Camera")) camera_panel();
    if (ImGui::CollapsingHeader("Transfer function")) tf_panel();
    if (ImGui::CollapsingHeader("Texture layers")) layers_panel();
    if (ImGui::CollapsingHeader("Light")) {
      bool c = ImGui::SliderFloat3("direction", s_.light.direction.data(), -1, 1);
      c |= ImGui::SliderFloat("ambient", &s_.light.ambient, 0, 1);
      c |= ImGui::SliderFloat("diffuse", &s_.light.diffuse, 0, 2);
      c |= ImGui::SliderFloat("specular", &s_.light.specular, 0, 2);
      if (c) changed();
    }
    ImGui::PopItemWidth();
    ImGui::End();
  }

  void paint_panel() {
    int t = int(tool_);
    ImGui::RadioButton("orbit", &t, 0);
    ImGui::SameLine();
    ImGui::RadioButton("cutaway", &t, 1);
    ImGui::SameLine();
    ImGui::RadioButton("brush", &t, 2);
    ImGui::SameLine();
    ImGui::RadioButton("label", &t, 3);
    tool_ = Tool(t);
    int layer = op_.layer + 1;
    std::string names = "picked";
    names.push_back('\0');
    for (std::size_t i = 0; i < s_.layers.size(); ++i) {
      names += "layer " + std::to_string(i);
      names.push_back('\0');
    }
    ImGui::Combo("layer", &layer, names.c_str());
    op_.layer = layer - 1;
    ImGui::SliderFloat("radius", &op_.radius, 1, 64);
    ImGui::SliderFloat("skin alpha", &op_.alpha, 0, 1);
    ImGui::SliderFloat("bevel", &op_.bevel, 0, 1);
    ImGui::ColorEdit4("color", op_.color.data());
    ImGui::SliderInt("depth (w layers)", &op_.depth, 0, 8);
    ImGui::InputText("text", &text_);
    ImGui::SliderFloat("text size", &op_.text_size, 6, 96);
  }

  void camera_panel() {
    render::Camera& c = s_.camera;
    bool ch = ImGui::SliderFloat("azimuth", &c.azimuth_deg, -360, 360);
    ch |= ImGui::SliderFloat("elevation", &c.elevation_deg, -89, 89);
    ch |= ImGui::SliderFloat("distance", &c.distance, 0.2f, 10);
    ch |= ImGui::SliderFloat("fov", &c.fov_deg, 5, 90);
    ch |= ImGui::Checkbox("orthographic", &c.ortho);
    // Back to the scene's camera (framed on what it shows when the scene gives no distance).
    if (ImGui::Button("reset view")) {
      c = scene_.settings.camera;
      ch = true;
    }
    if (ch) changed();
  }

  void tf_panel() {
    auto& pts = s_.tf.points;
    std::vector<float> alpha;
    for (const auto& p : pts) alpha.push_back(p.rgba[3]);
    ImGui::PlotLines("opacity", alpha.data(), int(alpha.size()), 0, nullptr, 0, 1, ImVec2(0, 50));
    bool ch = false;
    int remove = -1;
    for (std::size_t i = 0; i < pts.size(); ++i) {
      ImGui::PushID(int(i));
      ImGui::SetNextItemWidth(80);
      ch |= ImGui::DragFloat("##v", &pts[i].value, 5.0f);
      ImGui::SameLine();
      ch |= ImGui::ColorEdit4("##c", pts[i].rgba.data(), ImGuiColorEditFlags_NoInputs);
      ImGui::SameLine();
      if (ImGui::SmallButton("-") && pts.size() > 1) remove = int(i);
      ImGui::PopID();
    }
    if (remove >= 0) {
      pts.erase(pts.begin() + remove);
      ch = true;
    }
    if (ImGui::Button("add point")) {
      auto p = pts.back();
      p.value += 100;
      pts.push_back(p);
      ch = true;
    }
    if (ch) changed();
    if (!ImGui::IsAnyItemActive()) s_ = sorted_tf(std::move(s_));  // the edit is done
  }

  void layers_panel() {
    std::string names;
    for (const auto& t : scene_.textures) {
      names += t.procedural.empty() ? t.path.filename().string() : t.procedural;
      names.push_back('\0');
    }
    const std::pair<render::Effect, const char*> fx[] = {{render::Effect::color, "color"},
                                                         {render::Effect::bump, "bump"},
                                                         {render::Effect::displacement, "displace"},
                                                         {render::Effect::tam, "hatching"},
                                                         {render::Effect::alpha, "alpha"}};
    bool ch = false;
    for (std::size_t i = 0; i < s_.layers.size(); ++i) {
      render::TextureLayer& L = s_.layers[i];
      ImGui::PushID(int(i));
      ImGui::Text("layer %zu: [%g, %g]", i, double(L.value_lo), double(L.value_hi));
      ch |= ImGui::Combo("texture", &L.texture, names.c_str());
      for (std::size_t k = 0; k < std::size(fx); ++k) {
        bool on = (L.effects & render::effect_bit(fx[k].first)) != 0;
        if (k > 0) ImGui::SameLine();
        if (ImGui::Checkbox(fx[k].second, &on)) {
          L.effects ^= render::effect_bit(fx[k].first);
          ch = true;
        }
      }
      float sc[2] = {L.scale_u, L.scale_v};
      if (ImGui::DragFloat2("scale", sc, 0.05f, 0.01f, 100)) {
        L.scale_u = sc[0];
        L.scale_v = sc[1];
        ch = true;
      }
      if (ImGui::SliderInt("paint w layers", &L.w_layers, 1, 8)) {
        paint_changed_ = true;
        ch = true;
      }
      if (L.effects & render::effect_bit(render::Effect::displacement))
        ch |= ImGui::DragFloat("displacement", &L.displacement, 0.05f, -8, 8, "%.2f voxels");
      ImGui::PopID();
    }
    // Baked: the displaced volume is computed once per displacement setting (about a second
    // for a 256^2 x 108 scan on llvmpipe), then frames cost what the colour effect costs.
    bool bake = s_.displacement_mode == render::DisplacementMode::baked;
    if (ImGui::Checkbox("bake displacement", &bake)) {
      s_.displacement_mode =
          bake ? render::DisplacementMode::baked : render::DisplacementMode::per_sample;
      ch = true;
    }
    if (ImGui::IsItemHovered())
      ImGui::SetTooltip("faster frames; the relief is filtered to a voxel and shaded");
    if (ch) changed();
  }

  // --- script ----------------------------------------------------------------------------

  void step_script() {
    if (wait_frames_ > 0) {
      --wait_frames_;
      return;
    }
    if (next_ >= script_.size()) {
      script_.clear();
      // Under xvfb-run nobody can close the window: say why the process goes on.
      std::cerr << "view: " << args_.script
                << " ended without quit: the window stays open (end a script with quit to "
                   "close it)\n";
      return;
    }
    const ScriptLine& l = script_[next_++];
    const auto& w = l.words;
    // A script's pick, stroke and label coordinates are the rendered image's pixels: its size
    // is said before the first line that uses them, and again when it changes (the window, the
    // docked panel and --render-scale set it; the first frames may lay the panel out anew).
    if ((w[0] == "pick" || w[0] == "stroke" || w[0] == "label") &&
        (said_size_[0] != s_.width || said_size_[1] != s_.height)) {
      said_size_ = {s_.width, s_.height};
      std::cout << "view: " << args_.script << ": coordinates are pixels of the rendered image, "
                << s_.width << "x" << s_.height << "\n";
    }
    auto fail = [&](const std::string& why) -> void {
      throw InputError(args_.script, "line " + std::to_string(l.number) + ": " + why);
    };
    auto num = [&](std::size_t i) {
      if (i >= w.size()) fail("\"" + w[0] + "\" needs more numbers");
      try {
        return std::stof(w[i]);
      } catch (const std::exception&) {
        fail("\"" + w[i] + "\" is not a number");
      }
      return 0.0f;
    };
    // A point off the rendered image picks nothing: said as such, not as a miss of the object.
    auto warn_outside = [&](float x, float y) {
      if (x >= 0 && y >= 0 && x < float(s_.width) && y < float(s_.height)) return;
      std::cerr << "warning: " << args_.script << ": line " << l.number << ": " << x << " " << y
                << " lies outside the rendered image (" << s_.width << "x" << s_.height << ")\n";
    };
    const std::string& c = w[0];
    // A value out of its range is said, not taken: a colour of 255 or a zoom of 0 would draw
    // nothing useful and be saved so.
    auto in_range = [&](std::size_t i, float lo, float hi, const char* what) {
      const float x = num(i);
      if (!(x >= lo && x <= hi)) fail("\"" + w[0] + "\" " + what + ", got " + w[i]);
      return x;
    };
    if (c == "frames") {
      wait_frames_ = int(in_range(1, 0, 1e6f, "needs a frame count from 0"));
    } else if (c == "tool") {
      const std::string t = w.size() > 1 ? w[1] : "";
      if (t == "orbit")
        tool_ = Tool::orbit;
      else if (t == "cutaway")
        tool_ = Tool::cutaway;
      else if (t == "brush")
        tool_ = Tool::brush;
      else if (t == "label")
        tool_ = Tool::label;
      else
        fail("unknown tool \"" + t + "\" (orbit, cutaway, brush, label)");
    } else if (c == "radius") {
      op_.radius = in_range(1, 0.5f, 4096, "needs a radius in pixels from 0.5");
    } else if (c == "alpha") {
      op_.alpha = in_range(1, 0, 1, "needs an opacity from 0 to 1");
    } else if (c == "depth") {
      op_.depth = int(in_range(1, 0, 64, "needs a number of w layers from 0 to 64"));
    } else if (c == "text_size") {
      op_.text_size = in_range(1, 4, 512, "needs a glyph height in pixels from 4 to 512");
    } else if (c == "color") {
      for (std::size_t i = 0; i < 4; ++i)
        op_.color[i] = in_range(i + 1, 0, 1, "needs R G B A from 0 to 1 (not 0-255)");
    } else if (c == "layer") {
      const int n = int(s_.layers.size());
      op_.layer = w.size() > 1 && w[1] == "auto" ? -1 : int(num(1));
      if (op_.layer < -1 || op_.layer >= n)
        fail("no such texture layer: the scene has " + std::to_string(n) +
             (n ? " (0 to " + std::to_string(n - 1) + ")" : "") + ", or auto");
    } else if (c == "stroke") {
      if (w.size() < 3 || w.size() % 2 == 0) fail("stroke needs pairs X Y");
      if (tool_ != Tool::cutaway && tool_ != Tool::brush)
        fail("stroke needs tool cutaway or brush");
      std::vector<std::array<float, 2>> pl;
      for (std::size_t i = 1; i + 1 < w.size(); i += 2) {
        pl.push_back({num(i), num(i + 1)});
        warn_outside(pl.back()[0], pl.back()[1]);
      }
      push_undo();
      stroke(pl);
    } else if (c == "label") {
      if (l.rest.empty()) fail("label needs X Y TEXT");
      const float x = num(1), y = num(2);
      warn_outside(x, y);
      push_undo();
      try {
        label(x, y, l.rest);
      } catch (const render::LabelMissed& e) {
        // Said and passed over, as a click off the object is: the session goes on.
        undo_.pop_back();
        undo_ops_.pop_back();
        std::cerr << "warning: " << args_.script << ": line " << l.number << ": " << e.reason()
                  << "\n";
        status_ = "warning: " + e.reason();
      } catch (const InputError& e) {
        fail(e.reason());
      }
    } else if (c == "orbit") {
      orbit(num(1), num(2));
    } else if (c == "zoom") {
      s_.camera.distance /= in_range(1, 0.01f, 100, "needs a factor from 0.01 to 100 (2: closer)");
      changed();
    } else if (c == "pick") {
      // What a label or a stroke at (x, y) would land on, to stdout (the panel shows it under
      // the mouse).
      const float x = num(1), y = num(2);
      warn_outside(x, y);
      want_picks_ = true;  // from now on every frame is pickable, whatever the tool
      if (frame_.first_hit.rgba.empty()) render_frame();
      std::cout << "view: pick " << w[1] << " " << w[2] << ": "
                << pick_text(picks_for(op_.layer), x, y) << "\n";
    } else if (c == "undo") {
      undo();
    } else if (c == "save") {
      save(w.size() > 1 ? fs::path(w[1]) : save_path_);
    } else if (c == "screenshot") {
      if (w.size() < 2) fail("screenshot needs a PATH");
      screenshot_ = w[1];
    } else if (c == "quit") {
      quit_ = true;
    } else {
      fail("unknown command \"" + c + "\"");
    }
  }

  ViewArgs args_;
  render::Scene scene_;
  render::SceneData data_;
  render::Renderer r_;
  render::RenderSettings s_;
  render::RenderSettings drawn_;  ///< the last settings render() accepted
  render::PaintSet paint_;
  render::PaintSet base_paint_;       ///< the scene's paint images, under its operations
  std::vector<render::PaintOp> ops_;  ///< the operations painted, in order, with their views
  std::vector<render::PaintSet> undo_;
  std::vector<std::size_t> undo_ops_;          ///< ops_.size() at each undo step
  std::optional<render::PaintOp> stroke_;      ///< the mouse stroke being drawn
  render::PaintView frame_view_, layer_view_;  ///< the views frame_ and layer_frame_ were drawn in
  render::PaintOp last_op_;                    ///< the last operation applied, kept or not
  render::Frame frame_;
  bool want_picks_ = false;     ///< a script picked: frames keep their picking attachments
  render::Frame layer_frame_;   ///< picks on a deeper layer's surface (layer_picking)
  long view_generation_ = 0;    ///< counts the views drawn (camera, size, settings; not paint)
  long layer_frame_view_ = -1;  ///< view_generation_ when it was rendered
  int layer_frame_layer_ = -1;
  double last_bake_ms_ = 0;  // the last displacement bake's time (Frame::bake_ms)
  fs::path save_path_, autosave_path_, screenshot_;
  bool autosaved_ = false;  ///< the last save went to the autosave file, not the scene
  GLFWwindow* win_ = nullptr;
  GLuint tex_ = 0;
  ImVec2 panel_pos_{0, 0}, panel_size_{0, 0};  ///< the panel's window rectangle, last frame
  ImVec2 drawn_view_{0, 0};                    ///< view_rect's size at the last render
  bool dirty_ = true, paint_changed_ = false, unsaved_ = false, quit_ = false;
  bool view_changed_ = true;  ///< since the last render_frame (changed(true), a resize)
  bool edited_ = false;       ///< changed since the last save to the scene (autosaves do not count)
  bool recovering_ = false;   ///< an autosave opened with --save-as (see the constructor)
  Tool tool_ = Tool::orbit;
  /// The tools' settings.  Magenta, not white: the starter scenes' checker and bone are white.
  render::PaintOp op_ = [] {
    render::PaintOp o;
    o.color = {1.0f, 0.15f, 0.75f, 1.0f};
    return o;
  }();
  std::string text_ = "label", status_;
  std::array<float, 2> last_{0, 0};
  std::vector<ScriptLine> script_;
  std::array<int, 2> said_size_{0, 0};  ///< the image size last said to a script
  std::size_t next_ = 0;
  int wait_frames_ = 0;
  long frames_ = 0;
  Clock::time_point last_change_ = Clock::now(), last_save_ = Clock::now();
};

}  // namespace

Run add_view(CLI::App& app, const Globals&) {
  auto a = std::make_shared<ViewArgs>();
  auto* sub = app.add_subcommand(
      "view", "Interactive viewer: orbit, transfer function, layers, light, cutaways, labels");
  sub->add_option("SCENE", a->scene, "Scene file (.json, see docs/render.md)")->required();
  sub->add_option("--script", a->script,
                  "Run scripted events (frames, tool, stroke, label, save, screenshot, quit)");
  sub->add_option("--save-as", a->save_as,
                  "Save and autosave here (else saves go to SCENE, autosaves to "
                  "SCENE.autosave.json)");
  sub->add_option("--window-size", a->window, "Window size WxH (default 1024x768)");
  sub->add_option("--render-scale", a->render_scale,
                  "Rendered pixels per window pixel (llvmpipe: 0.5 keeps it interactive)")
      ->check(CLI::Range(0.1, 2.0));
  sub->add_option("--autosave", a->autosave, "Save after this many idle seconds (0: never)")
      ->check(CLI::Range(0.0, 86400.0));
  return [a] {
    if (!a->window.empty()) {
      std::smatch m;
      if (!std::regex_match(a->window, m, std::regex(R"((\d{2,4})x(\d{2,4}))")))
        throw InputError("--window-size", "expected WxH, e.g. 1024x768, got \"" + a->window + "\"");
      a->width = std::stoi(m[1]);
      a->height = std::stoi(m[2]);
    }
    Viewer v(*a);
    return v.run();
  };
}

}  // namespace strata::cli
