// PNG through libpng, into memory (write_png in render.cpp stores the bytes atomically).
#include <png.h>

#include <csetjmp>
#include <cstdio>

#include "sim/render.h"

namespace skl::sim {

namespace {

struct PngSink {
  std::vector<std::uint8_t>* out;
  char message[256];
};

void on_error(png_structp png, png_const_charp message) {
  auto* sink = static_cast<PngSink*>(png_get_error_ptr(png));
  std::snprintf(sink->message, sizeof sink->message, "%s", message);
  png_longjmp(png, 1);
}
// The engine never talks to the terminal, and libpng's default prints warnings to stderr.
void on_warning(png_structp, png_const_charp) {}

void on_write(png_structp png, png_bytep data, png_size_t n) {
  auto* sink = static_cast<PngSink*>(png_get_io_ptr(png));
  sink->out->insert(sink->out->end(), data, data + n);
}
void on_flush(png_structp) {}

// libpng reports errors by longjmp, so this function holds nothing with a destructor: the
// longjmp may leave it from anywhere below setjmp.
bool encode(const Image& image, PngSink& sink) {
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, on_error, on_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    return false;
  }
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, &sink, on_write, on_flush);
  png_set_IHDR(png, info, static_cast<png_uint_32>(image.width), static_cast<png_uint_32>(image.height), 8,
               PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  const size_t stride = static_cast<size_t>(image.width) * 3;
  for (int y = 0; y < image.height; ++y)
    png_write_row(png, const_cast<png_bytep>(image.rgb.data() + static_cast<size_t>(y) * stride));
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

}  // namespace

Result<std::vector<std::uint8_t>> encode_png(const Image& image) {
  if (image.width <= 0 || image.height <= 0) return Error::invalid("the picture is empty");
  if (image.rgb.size() != static_cast<size_t>(image.width) * image.height * 3)
    return Error::invalid("the picture's pixels do not match its size " + std::to_string(image.width) + "x" +
                          std::to_string(image.height));
  std::vector<std::uint8_t> out;
  PngSink sink{&out, "out of memory"};
  if (!encode(image, sink)) return Error::failed(std::string("libpng: ") + sink.message);
  return out;
}

}  // namespace skl::sim
