#pragma once
// Headless OpenGL: an EGL surfaceless context (Mesa llvmpipe on machines without a GPU, the
// vendor driver on a GPU) and small RAII owners for the GL objects the renderer uses.
// GL failures throw std::runtime_error with the GL info log; bad input is strata::InputError.
#include <cstdint>
#include <string>
#include <string_view>

namespace strata::render::gl {

/// Owns the EGL display and a GL 4.5 core context, current on the creating thread.  One per
/// process is enough; `shared()` gives a lazily created one that is never destroyed.
class Context {
 public:
  Context();
  ~Context();
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  static Context& shared();
  /// "llvmpipe (LLVM 15.0.6, 256 bits)" or the GPU's name.
  const std::string& renderer() const { return renderer_; }
  void make_current();

 private:
  void* display_ = nullptr;
  void* context_ = nullptr;
  std::string renderer_;
};

/// Throws std::runtime_error("<what>: GL error 0x...") if glGetError reports an error.
void check(std::string_view what);

/// Moveable owner of one GL name; `Deleter` frees it.
template <void (*Deleter)(std::uint32_t)>
class Handle {
 public:
  Handle() = default;
  explicit Handle(std::uint32_t id) : id_(id) {}
  ~Handle() { reset(); }
  Handle(Handle&& o) noexcept : id_(o.id_) { o.id_ = 0; }
  Handle& operator=(Handle&& o) noexcept {
    if (this != &o) {
      reset();
      id_ = o.id_;
      o.id_ = 0;
    }
    return *this;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  std::uint32_t id() const { return id_; }
  explicit operator bool() const { return id_ != 0; }
  void reset() {
    if (id_) Deleter(id_);
    id_ = 0;
  }

 private:
  std::uint32_t id_ = 0;
};

void delete_texture(std::uint32_t id);
void delete_program(std::uint32_t id);
void delete_framebuffer(std::uint32_t id);
void delete_vertex_array(std::uint32_t id);
void delete_buffer(std::uint32_t id);

using Texture = Handle<&delete_texture>;
using Program = Handle<&delete_program>;
using Framebuffer = Handle<&delete_framebuffer>;
using VertexArray = Handle<&delete_vertex_array>;
using Buffer = Handle<&delete_buffer>;

/// A new texture name of `target` (GL_TEXTURE_3D, ...), created with glCreateTextures.
Texture make_texture(std::uint32_t target);

/// Compiles and links a program from a vertex and a fragment shader; on failure throws with the
/// info log, prefixed by `name`.
Program link_program(std::string_view name, const std::string& vertex, const std::string& fragment);

}  // namespace strata::render::gl
