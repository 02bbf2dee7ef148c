#include "strata/render/annotation.h"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <algorithm>
#include <climits>
#include <cstdlib>
#include <memory>

#include "strata/util/error.h"

namespace strata::render {

namespace {

/// UTF-8 to code points; invalid bytes become U+FFFD, so any string rasterizes.
std::vector<char32_t> decode_utf8(const std::string& s) {
  std::vector<char32_t> out;
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    int n = c < 0x80 ? 0 : (c >> 5) == 6 ? 1 : (c >> 4) == 14 ? 2 : (c >> 3) == 30 ? 3 : -1;
    if (n < 0 || (n > 0 && i + std::size_t(n) >= s.size())) {
      out.push_back(0xFFFD);
      ++i;
      continue;
    }
    char32_t cp = n == 0 ? c : char32_t(c & (0x3F >> n));
    bool ok = true;
    for (int k = 1; k <= n; ++k) {
      const auto d = static_cast<unsigned char>(s[i + std::size_t(k)]);
      ok = ok && (d >> 6) == 2;
      cp = (cp << 6) | (d & 0x3F);
    }
    out.push_back(ok ? cp : 0xFFFD);
    i += ok ? std::size_t(n) + 1 : 1;
  }
  return out;
}

struct FtLibrary {
  FT_Library lib = nullptr;
  FtLibrary() {
    if (FT_Init_FreeType(&lib)) throw std::runtime_error("FreeType: cannot initialize");
  }
  ~FtLibrary() { FT_Done_FreeType(lib); }
};

struct FtFace {
  FT_Face face = nullptr;
  ~FtFace() {
    if (face) FT_Done_Face(face);
  }
};

}  // namespace

std::filesystem::path label_font() {
  const char* env = std::getenv("STRATA_FONT");
  const std::filesystem::path p =
      env && *env ? std::filesystem::path(env)
                  : std::filesystem::path("/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(p, ec))
    throw InputError(p.string(),
                     "label font not found (install fonts-dejavu-core, or set STRATA_FONT)");
  return p;
}

TextBitmap rasterize_text(const std::string& text, int pixel_height) {
  if (text.empty()) throw InputError("label", "empty text");
  const std::filesystem::path font = label_font();
  FtLibrary ft;
  FtFace f;
  if (FT_New_Face(ft.lib, font.c_str(), 0, &f.face))
    throw InputError(font.string(), "FreeType cannot open the font");
  FT_Set_Pixel_Sizes(f.face, 0, FT_UInt(std::clamp(pixel_height, 4, 512)));
  // Two passes: the ink's extent from the glyph metrics, then the glyphs drawn into it.
  struct Placed {
    int x, y, w, h;
    std::vector<std::uint8_t> bits;
  };
  std::vector<Placed> glyphs;
  int pen = 0, x0 = INT_MAX, y0 = INT_MAX, x1 = INT_MIN, y1 = INT_MIN;
  FT_UInt prev = 0;
  for (char32_t cp : decode_utf8(text)) {
    const FT_UInt gi = FT_Get_Char_Index(f.face, FT_ULong(cp));
    if (prev && gi && FT_HAS_KERNING(f.face)) {
      FT_Vector k;
      if (!FT_Get_Kerning(f.face, prev, gi, FT_KERNING_DEFAULT, &k)) pen += int(k.x >> 6);
    }
    prev = gi;
    if (FT_Load_Glyph(f.face, gi, FT_LOAD_RENDER)) continue;
    const FT_GlyphSlot g = f.face->glyph;
    Placed p{pen + g->bitmap_left, -g->bitmap_top, int(g->bitmap.width), int(g->bitmap.rows), {}};
    p.bits.resize(std::size_t(p.w) * std::size_t(p.h));
    for (int r = 0; r < p.h; ++r)
      for (int c = 0; c < p.w; ++c)
        p.bits[std::size_t(r * p.w + c)] = g->bitmap.buffer[r * g->bitmap.pitch + c];
    if (p.w > 0 && p.h > 0) {
      x0 = std::min(x0, p.x);
      y0 = std::min(y0, p.y);
      x1 = std::max(x1, p.x + p.w);
      y1 = std::max(y1, p.y + p.h);
    }
    pen += int(g->advance.x >> 6);
    glyphs.push_back(std::move(p));
  }
  if (x0 > x1) throw InputError("label", "text \"" + text + "\" has no visible glyph");
  TextBitmap out;
  out.width = x1 - x0 + 2;
  out.height = y1 - y0 + 2;
  out.coverage.assign(std::size_t(out.width) * std::size_t(out.height), 0);
  for (const Placed& p : glyphs)
    for (int r = 0; r < p.h; ++r)
      for (int c = 0; c < p.w; ++c) {
        std::uint8_t& o = out.coverage[std::size_t(p.y + r - y0 + 1) * std::size_t(out.width) +
                                       std::size_t(p.x + c - x0 + 1)];
        o = std::max(o, p.bits[std::size_t(r * p.w + c)]);
      }
  return out;
}

}  // namespace strata::render
