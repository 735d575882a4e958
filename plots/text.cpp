#include "plots/text.h"

#include <ft2build.h>
#include FT_FREETYPE_H

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <unordered_map>
#include <utility>

#include "plots/error.h"

namespace imr::plots {
namespace {

// Decodes one UTF-8 sequence at text[i], advancing i.
char32_t decode_utf8(std::string_view text, std::size_t& i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[k]); };
  const unsigned char lead = byte(i);
  int extra = 0;
  char32_t cp = 0;
  if (lead < 0x80) {
    cp = lead;
  } else if ((lead & 0xe0) == 0xc0) {
    cp = lead & 0x1f, extra = 1;
  } else if ((lead & 0xf0) == 0xe0) {
    cp = lead & 0x0f, extra = 2;
  } else if ((lead & 0xf8) == 0xf0) {
    cp = lead & 0x07, extra = 3;
  } else {
    throw PlotError("invalid UTF-8 in text: \"" + std::string(text) + "\"");
  }
  for (int k = 1; k <= extra; ++k) {
    if (i + k >= text.size() || (byte(i + k) & 0xc0) != 0x80)
      throw PlotError("invalid UTF-8 in text: \"" + std::string(text) + "\"");
    cp = (cp << 6) | (byte(i + k) & 0x3f);
  }
  i += 1 + extra;
  return cp;
}

const std::unordered_map<std::string_view, char32_t>& named_symbols() {
  static const std::unordered_map<std::string_view, char32_t> table = {
      {"alpha", U'α'},   {"beta", U'β'},    {"gamma", U'γ'},   {"delta", U'δ'},
      {"epsilon", U'ε'}, {"zeta", U'ζ'},    {"eta", U'η'},     {"theta", U'θ'},
      {"iota", U'ι'},    {"kappa", U'κ'},   {"lambda", U'λ'},  {"mu", U'μ'},
      {"nu", U'ν'},      {"xi", U'ξ'},      {"pi", U'π'},      {"rho", U'ρ'},
      {"sigma", U'σ'},   {"tau", U'τ'},     {"upsilon", U'υ'}, {"phi", U'φ'},
      {"chi", U'χ'},     {"psi", U'ψ'},     {"omega", U'ω'},   {"Gamma", U'Γ'},
      {"Delta", U'Δ'},   {"Theta", U'Θ'},   {"Lambda", U'Λ'},  {"Xi", U'Ξ'},
      {"Pi", U'Π'},      {"Sigma", U'Σ'},   {"Phi", U'Φ'},     {"Psi", U'Ψ'},
      {"Omega", U'Ω'},   {"minus", U'−'},   {"pm", U'±'},      {"times", U'×'},
      {"cdot", U'·'},    {"infty", U'∞'},   {"le", U'≤'},      {"ge", U'≥'},
      {"approx", U'≈'},  {"deg", U'°'},
  };
  return table;
}

constexpr char32_t combining_circumflex = 0x0302;

class MarkupParser {
 public:
  explicit MarkupParser(std::string_view text) : text_(text) {}

  std::vector<MarkupGlyph> parse() {
    parse_sequence(ScriptLevel::normal, /*inside_group=*/false);
    return std::move(glyphs_);
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    throw PlotError("bad text markup \"" + std::string(text_) + "\": " + why);
  }

  void parse_sequence(ScriptLevel level, bool inside_group) {
    while (pos_ < text_.size()) {
      if (text_[pos_] == '}') {
        if (!inside_group) fail("unmatched '}'");
        ++pos_;
        return;
      }
      parse_atom(level);
    }
    if (inside_group) fail("missing '}'");
  }

  // Either a {group} or a single (possibly named, possibly hatted) character.
  void parse_group_or_atom(ScriptLevel level) {
    if (pos_ >= text_.size()) fail("nothing after '_', '^' or \\hat");
    if (text_[pos_] == '{') {
      ++pos_;
      parse_sequence(level, /*inside_group=*/true);
    } else {
      parse_atom(level);
    }
  }

  void parse_atom(ScriptLevel level) {
    const char c = text_[pos_];
    if (c == '_' || c == '^') {
      ++pos_;
      parse_group_or_atom(c == '_' ? ScriptLevel::subscript : ScriptLevel::superscript);
      return;
    }
    if (c == '{') {
      ++pos_;
      parse_sequence(level, /*inside_group=*/true);
      return;
    }
    if (c == '\\') {
      ++pos_;
      if (pos_ >= text_.size()) fail("trailing backslash");
      const char next = text_[pos_];
      if (next == '_' || next == '^' || next == '{' || next == '}' || next == '\\') {
        ++pos_;
        glyphs_.push_back({static_cast<char32_t>(next), level, false});
        return;
      }
      std::size_t end = pos_;
      while (end < text_.size() && std::isalpha(static_cast<unsigned char>(text_[end]))) ++end;
      const std::string_view name = text_.substr(pos_, end - pos_);
      pos_ = end;
      if (name == "hat") {
        const std::size_t first = glyphs_.size();
        parse_group_or_atom(level);
        for (std::size_t k = first; k < glyphs_.size(); ++k) glyphs_[k].hat = true;
        return;
      }
      const auto& table = named_symbols();
      const auto found = table.find(name);
      if (found == table.end()) fail("unknown name \\" + std::string(name));
      glyphs_.push_back({found->second, level, false});
      return;
    }
    const char32_t cp = decode_utf8(text_, pos_);
    if (cp == combining_circumflex) {
      if (glyphs_.empty()) fail("combining circumflex with nothing to sit on");
      glyphs_.back().hat = true;
      return;
    }
    glyphs_.push_back({cp, level, false});
  }

  std::string_view text_;
  std::size_t pos_ = 0;
  std::vector<MarkupGlyph> glyphs_;
};

struct GlyphImage {
  int width = 0, rows = 0;
  int left = 0, top = 0;  // bitmap offset from the pen position (top is upwards)
  double advance = 0;
  std::vector<std::uint8_t> coverage;
};

// Where a glyph's bitmap landed in the line, relative to pen start and baseline (y down).
struct PlacedGlyph {
  const GlyphImage* image;
  int x, y;  // top-left of the bitmap
};

}  // namespace

std::vector<MarkupGlyph> parse_markup(std::string_view markup) {
  return MarkupParser(markup).parse();
}

struct Font::Impl {
  std::filesystem::path path;
  FT_Library library = nullptr;
  FT_Face face = nullptr;
  std::map<std::pair<char32_t, long>, GlyphImage> glyph_cache;
  std::map<std::pair<std::string, long>, TextBitmap> text_cache;

  ~Impl() {
    if (face) FT_Done_Face(face);
    if (library) FT_Done_FreeType(library);
  }

  void set_size(long size_26_6) {
    if (FT_Set_Char_Size(face, 0, size_26_6, 72, 72) != 0)
      throw PlotError("FreeType cannot scale " + path.string());
  }

  const GlyphImage& glyph(char32_t cp, long size_26_6) {
    const auto key = std::make_pair(cp, size_26_6);
    if (auto found = glyph_cache.find(key); found != glyph_cache.end()) return found->second;
    set_size(size_26_6);
    // A missing glyph renders as the font's .notdef box, which is visible
    // and honest, rather than silently dropping the character.
    if (FT_Load_Char(face, cp, FT_LOAD_RENDER) != 0)
      throw PlotError("FreeType cannot render U+" + std::to_string(static_cast<unsigned>(cp)));
    const FT_GlyphSlot slot = face->glyph;
    GlyphImage image;
    image.width = static_cast<int>(slot->bitmap.width);
    image.rows = static_cast<int>(slot->bitmap.rows);
    image.left = slot->bitmap_left;
    image.top = slot->bitmap_top;
    image.advance = slot->advance.x / 64.0;
    image.coverage.resize(static_cast<std::size_t>(image.width) * image.rows);
    for (int row = 0; row < image.rows; ++row)
      std::copy_n(slot->bitmap.buffer + row * slot->bitmap.pitch, image.width,
                  image.coverage.begin() + static_cast<std::ptrdiff_t>(row) * image.width);
    return glyph_cache.emplace(key, std::move(image)).first->second;
  }

  TextBitmap layout(std::string_view markup, double pixel_size) {
    const std::vector<MarkupGlyph> glyphs = parse_markup(markup);
    const long normal_size = std::lround(pixel_size * 64);
    const long script_size = std::lround(pixel_size * 0.7 * 64);

    set_size(normal_size);
    const int ascender = static_cast<int>(std::ceil(face->size->metrics.ascender / 64.0));
    const int descender = static_cast<int>(std::floor(face->size->metrics.descender / 64.0));

    std::vector<PlacedGlyph> placed;
    double pen = 0;
    for (const MarkupGlyph& g : glyphs) {
      const long size = g.level == ScriptLevel::normal ? normal_size : script_size;
      const int shift = g.level == ScriptLevel::subscript     ? static_cast<int>(std::lround(0.24 * pixel_size))
                        : g.level == ScriptLevel::superscript ? -static_cast<int>(std::lround(0.40 * pixel_size))
                                                              : 0;
      const GlyphImage& image = glyph(g.codepoint, size);
      const int x = static_cast<int>(std::lround(pen)) + image.left;
      const int y = shift - image.top;
      placed.push_back({&image, x, y});
      if (g.hat && image.rows > 0) {
        const GlyphImage& hat = glyph(combining_circumflex, size);
        const double gap = std::max(1.0, 0.06 * size / 64.0);
        const int hat_x = static_cast<int>(std::lround(x + image.width / 2.0 - hat.width / 2.0));
        const int hat_y = static_cast<int>(std::lround(y - gap - hat.rows));
        placed.push_back({&hat, hat_x, hat_y});
      }
      pen += image.advance;
    }

    int left = 0, right = static_cast<int>(std::ceil(pen));
    int top = -ascender, bottom = -descender;
    for (const PlacedGlyph& p : placed) {
      if (p.image->width == 0 || p.image->rows == 0) continue;
      left = std::min(left, p.x);
      right = std::max(right, p.x + p.image->width);
      top = std::min(top, p.y);
      bottom = std::max(bottom, p.y + p.image->rows);
    }

    TextBitmap bitmap;
    bitmap.width = std::max(1, right - left);
    bitmap.height = bottom - top;
    bitmap.baseline = -top;
    bitmap.alpha.assign(static_cast<std::size_t>(bitmap.width) * bitmap.height, 0);
    for (const PlacedGlyph& p : placed) {
      for (int row = 0; row < p.image->rows; ++row) {
        for (int col = 0; col < p.image->width; ++col) {
          const int bx = p.x - left + col, by = p.y - top + row;
          std::uint8_t& target = bitmap.alpha[static_cast<std::size_t>(by) * bitmap.width + bx];
          target = std::max(target, p.image->coverage[static_cast<std::size_t>(row) * p.image->width + col]);
        }
      }
    }
    return bitmap;
  }
};

Font::Font(const std::filesystem::path& path) : impl_(std::make_unique<Impl>()) {
  impl_->path = path;
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error))
    throw PlotError("font file not found: " + path.string() +
                    " (install fonts-dejavu-core, or pass another TrueType font path)");
  if (FT_Init_FreeType(&impl_->library) != 0) throw PlotError("FreeType failed to initialise");
  if (FT_New_Face(impl_->library, path.c_str(), 0, &impl_->face) != 0)
    throw PlotError("FreeType cannot read the font file " + path.string());
}

Font::~Font() = default;

const std::filesystem::path& Font::path() const { return impl_->path; }

const TextBitmap& Font::rasterize(std::string_view markup, double pixel_size) {
  if (!(pixel_size > 0)) throw PlotError("text size must be positive");
  const auto key = std::make_pair(std::string(markup), std::lround(pixel_size * 64));
  if (auto found = impl_->text_cache.find(key); found != impl_->text_cache.end())
    return found->second;
  // Figures draw a bounded set of labels; a runaway caller should not grow
  // the cache forever.
  if (impl_->text_cache.size() > 4096) impl_->text_cache.clear();
  return impl_->text_cache.emplace(key, impl_->layout(markup, pixel_size)).first->second;
}

}  // namespace imr::plots
