#pragma once
/// \file PNG encoding of 8-bit images, on zlib alone. The command's pictures used OpenCV's imgcodecs, whose
/// Debian build loads about 140 shared libraries (GDAL, HDF5, Poppler, ...) at every start of the program,
/// before `naograsp` could answer anything. Decoding is left to the users' tools.

#include <cstddef>
#include <cstdint>
#include <string>

namespace naograsp::perception {

/// The PNG file of a `width` x `height` image with `channels` 8-bit channels per pixel: 1 (grey), 3 (blue,
/// green, red: OpenCV's order) or 4 (blue, green, red, alpha); rows start `stride` bytes apart. Written as
/// grey, RGB or RGBA, 8 bits per channel, each row with the "Sub" filter, zlib level 1 (fast, as OpenCV's
/// default). Throws std::invalid_argument for sizes or channel counts it cannot encode.
std::string encodePng(int width, int height, int channels, const std::uint8_t* pixels, std::size_t stride);

}  // namespace naograsp::perception
