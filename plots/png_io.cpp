#include "plots/png_io.h"

#include <png.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>

#include "plots/error.h"

namespace imr::plots {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const {
    if (f) std::fclose(f);
  }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

// libpng reports errors by longjmp. Throwing through its C frames is not
// safe, so its error callback records the message and jumps back into the
// small C-style functions below, which own no C++ objects across setjmp.
struct PngErrorSink {
  char message[256] = "unknown error";
};

void record_png_error(png_structp png, png_const_charp message) {
  auto* sink = static_cast<PngErrorSink*>(png_get_error_ptr(png));
  std::snprintf(sink->message, sizeof sink->message, "%s", message);
  png_longjmp(png, 1);
}
void ignore_png_warning(png_structp, png_const_charp) {}

bool all_opaque(const Image& image) {
  for (std::size_t i = 3; i < image.rgba.size(); i += 4)
    if (image.rgba[i] != 255) return false;
  return true;
}

// Returns false and fills sink on failure.
bool encode(std::FILE* file, const Image& image, bool opaque, PngErrorSink& sink) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, record_png_error,
                                            ignore_png_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_init_io(png, file);
  png_set_IHDR(png, info, image.width, image.height, 8,
               opaque ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_RGBA, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (opaque) png_set_filler(png, 0, PNG_FILLER_AFTER);  // rows carry alpha; drop it
  for (int y = 0; y < image.height; ++y)
    png_write_row(png, &image.rgba[static_cast<std::size_t>(y) * image.width * 4]);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

// Reads the header into width/height, then (if image is non-null) the pixels.
bool decode(std::FILE* file, Image& image, PngErrorSink& sink) {
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &sink, record_png_error, ignore_png_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info || setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  png_init_io(png, file);
  png_read_info(png, info);
  // Normalise every PNG flavour to RGBA8.
  png_set_expand(png);
  png_set_strip_16(png);
  png_set_gray_to_rgb(png);
  png_set_filler(png, 0xff, PNG_FILLER_AFTER);
  png_read_update_info(png, info);
  image.width = static_cast<int>(png_get_image_width(png, info));
  image.height = static_cast<int>(png_get_image_height(png, info));
  if (png_get_rowbytes(png, info) != static_cast<std::size_t>(image.width) * 4) {
    std::snprintf(sink.message, sizeof sink.message, "unsupported PNG layout");
    png_destroy_read_struct(&png, &info, nullptr);
    return false;
  }
  image.rgba.resize(static_cast<std::size_t>(image.width) * image.height * 4);
  for (int y = 0; y < image.height; ++y)
    png_read_row(png, &image.rgba[static_cast<std::size_t>(y) * image.width * 4], nullptr);
  png_read_end(png, nullptr);
  png_destroy_read_struct(&png, &info, nullptr);
  return true;
}

}  // namespace

void write_png(const std::filesystem::path& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0)
    throw PlotError("write_png: empty image for " + path.string());
  std::filesystem::path temp = path;
  temp += ".tmp." + std::to_string(::getpid());
  {
    errno = 0;
    FilePtr file(std::fopen(temp.c_str(), "wb"));
    if (!file)
      throw PlotError("cannot open " + temp.string() + " for writing: " + std::strerror(errno));
    PngErrorSink sink;
    errno = 0;
    const bool encoded = encode(file.get(), image, all_opaque(image), sink);
    const bool flushed = encoded && std::fflush(file.get()) == 0;
    if (!flushed) {
      // libpng reports a failed fwrite as "Write Error": errno says why.
      const std::string why = errno ? std::strerror(errno) : sink.message;
      file.reset();
      std::error_code ignored;
      std::filesystem::remove(temp, ignored);
      throw PlotError("cannot write " + temp.string() + ": " + why);
    }
  }
  std::error_code error;
  std::filesystem::rename(temp, path, error);
  if (error) {
    std::error_code ignored;
    std::filesystem::remove(temp, ignored);
    throw PlotError("cannot rename " + temp.string() + " to " + path.string() + ": " +
                    error.message());
  }
}

Image read_png(const std::filesystem::path& path) {
  FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) throw PlotError("cannot open " + path.string());
  Image image;
  PngErrorSink sink;
  if (!decode(file.get(), image, sink))
    throw PlotError("cannot read PNG " + path.string() + ": " + sink.message);
  return image;
}

}  // namespace imr::plots
