#pragma once
// PNG files through libpng. Writing goes to a temporary file beside the target
// and is renamed over it, so a reader never sees half an image.

#include <filesystem>

#include "plots/image.h"

namespace imr::plots {

// Writes RGB when every pixel is opaque (figures are), RGBA otherwise.
void write_png(const std::filesystem::path& path, const Image& image);

// Always returns RGBA8 (alpha 255 for files without an alpha channel).
Image read_png(const std::filesystem::path& path);

}  // namespace imr::plots
