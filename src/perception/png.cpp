// PNG encoder (ISO/IEC 15948): signature, IHDR, one IDAT with the zlib stream of the filtered rows, IEND.
#include "naograsp/perception/png.hpp"

#include <zlib.h>

#include <limits>
#include <stdexcept>
#include <vector>

namespace naograsp::perception {

namespace {

void put32(std::string& out, std::uint32_t v) {
  out.push_back(char(v >> 24)), out.push_back(char(v >> 16)), out.push_back(char(v >> 8)), out.push_back(char(v));
}

// A chunk: length, type, data, CRC-32 of type and data.
void chunk(std::string& out, const char type[5], const std::uint8_t* data, std::size_t n) {
  put32(out, std::uint32_t(n));
  const std::size_t at = out.size();
  out.append(type, 4);
  if (n) out.append(reinterpret_cast<const char*>(data), n);
  const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(out.data() + at), uInt(n + 4));
  put32(out, std::uint32_t(crc));
}

}  // namespace

std::string encodePng(int width, int height, int channels, const std::uint8_t* pixels, std::size_t stride) {
  if (width <= 0 || height <= 0) throw std::invalid_argument("encodePng: the image is empty");
  if (channels != 1 && channels != 3 && channels != 4)
    throw std::invalid_argument("encodePng: " + std::to_string(channels) + " channels (1, 3 or 4 are encoded)");
  const std::size_t row = std::size_t(width) * std::size_t(channels);
  if (stride < row || !pixels) throw std::invalid_argument("encodePng: rows shorter than the width");
  // zlib takes uLong sizes, and a PNG chunk holds at most 2^31 - 1 bytes.
  const double raw_bytes = double(row + 1) * double(height);
  if (raw_bytes > 1.0e9) throw std::invalid_argument("encodePng: the image is too large (over 1 GB of pixels)");
  // Filtered rows: a filter byte, then each byte minus the same channel of the pixel to its left ("Sub"),
  // after reordering BGR(A) to RGB(A).
  std::vector<std::uint8_t> raw((row + 1) * std::size_t(height));
  std::vector<std::uint8_t> line(channels == 1 ? 0 : row);
  for (int y = 0; y < height; ++y) {
    const std::uint8_t* src = pixels + std::size_t(y) * stride;
    if (channels != 1)
      for (int x = 0; x < width; ++x) {
        const std::uint8_t* p = src + std::size_t(x) * std::size_t(channels);
        std::uint8_t* q = &line[std::size_t(x) * std::size_t(channels)];
        q[0] = p[2], q[1] = p[1], q[2] = p[0];
        if (channels == 4) q[3] = p[3];
      }
    const std::uint8_t* rgb = channels == 1 ? src : line.data();  // grey rows need no reordering
    std::uint8_t* dst = &raw[std::size_t(y) * (row + 1)];
    dst[0] = 1;  // Sub
    for (std::size_t k = 0; k < row; ++k)
      dst[1 + k] = std::uint8_t(rgb[k] - (k >= std::size_t(channels) ? rgb[k - std::size_t(channels)] : 0));
  }
  uLongf packed_n = compressBound(uLong(raw.size()));
  std::vector<std::uint8_t> packed(packed_n);
  if (compress2(packed.data(), &packed_n, raw.data(), uLong(raw.size()), 1) != Z_OK)
    throw std::runtime_error("encodePng: zlib could not compress the image");
  std::string out("\x89PNG\r\n\x1a\n", 8);
  std::uint8_t ihdr[13];
  const auto be = [](std::uint8_t* p, std::uint32_t v) {
    p[0] = std::uint8_t(v >> 24), p[1] = std::uint8_t(v >> 16), p[2] = std::uint8_t(v >> 8), p[3] = std::uint8_t(v);
  };
  be(ihdr, std::uint32_t(width)), be(ihdr + 4, std::uint32_t(height));
  ihdr[8] = 8;                                                   // bits per channel
  ihdr[9] = channels == 1 ? 0 : channels == 3 ? 2 : 6;           // grey, RGB, RGBA
  ihdr[10] = 0, ihdr[11] = 0, ihdr[12] = 0;                      // deflate, adaptive filters, no interlace
  out.reserve(8 + 25 + 12 + packed_n + 12);
  chunk(out, "IHDR", ihdr, sizeof ihdr);
  chunk(out, "IDAT", packed.data(), packed_n);
  chunk(out, "IEND", nullptr, 0);
  return out;
}

}  // namespace naograsp::perception
