#pragma once
// Text with FreeType and DejaVu Sans, with a small markup for what axis
// labels in drive papers need:
//
//   \omega \psi \lambda ... \Omega   Greek letters by name (UTF-8 works too: ω ψ)
//   \hat{\omega}  or  ω̂ (U+0302)    a hat centred over the letter's ink
//   T_L  x_{12}                      subscript: one character, or a {group}
//   x^2  e^{-t}                      superscript
//   \minus \pm \times \cdot \infty \le \ge \approx \deg   a few symbols
//   \_ \^ \{ \} \\                   the literal characters
//
// Negative numbers should use the true minus sign U+2212 (tick labels do).

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace imr::plots {

inline constexpr char default_font_path[] = "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf";

enum class ScriptLevel { normal, subscript, superscript };

struct MarkupGlyph {
  char32_t codepoint = 0;
  ScriptLevel level = ScriptLevel::normal;
  bool hat = false;
  friend bool operator==(const MarkupGlyph&, const MarkupGlyph&) = default;
};

// Throws PlotError on malformed UTF-8, an unknown \name or an unclosed group.
std::vector<MarkupGlyph> parse_markup(std::string_view markup);

// Coverage (0..255) of one line of text. The bitmap spans the font's full
// line height (ascender to descender) and every glyph's ink, so anything
// drawn lies inside it.
struct TextBitmap {
  int width = 0;
  int height = 0;
  int baseline = 0;  // rows from the top of the bitmap to the baseline
  std::vector<std::uint8_t> alpha;  // width * height, top row first
};

class Font {
 public:
  // Throws PlotError when the file is missing or FreeType cannot read it.
  explicit Font(const std::filesystem::path& path);
  ~Font();
  Font(const Font&) = delete;
  Font& operator=(const Font&) = delete;

  // Rasterizes markup at pixel_size (the em size in pixels). Results are
  // cached: figures ask for the same tick labels on every redraw.
  const TextBitmap& rasterize(std::string_view markup, double pixel_size);

  const std::filesystem::path& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace imr::plots
