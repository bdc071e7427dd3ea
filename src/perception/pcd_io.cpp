// PCD v0.7 reader/writer. Format reference: PCL's pcd_io.cpp (header keys, the field-by-field layout of
// binary_compressed data) and liblzf (Marc Lehmann) for the LZF stream format.
#include "naograsp/perception/pcd_io.hpp"
#include "perception/lzf.hpp"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <sstream>
#include <vector>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/budget.hpp"
#include "naograsp/core/error.hpp"
#include "naograsp/core/memory.hpp"

namespace naograsp::perception {
namespace detail {

bool lzfDecompress(const unsigned char* in, std::size_t in_size, unsigned char* out, std::size_t out_size) {
  const unsigned char* ip = in;
  const unsigned char* const in_end = in + in_size;
  unsigned char* op = out;
  unsigned char* const out_end = out + out_size;
  while (ip < in_end) {
    unsigned int ctrl = *ip++;
    if (ctrl < 32) {  // literal run of ctrl + 1 bytes
      const std::size_t len = ctrl + 1;
      if (std::size_t(out_end - op) < len || std::size_t(in_end - ip) < len) return false;
      // A fixed 32-byte copy where both sides have room (the bytes past len are overwritten next).
      if (out_end - op >= 32 && in_end - ip >= 32) std::memcpy(op, ip, 32);
      else std::memcpy(op, ip, len);
      op += len;
      ip += len;
    } else {  // back reference
      std::size_t len = ctrl >> 5;
      std::size_t back = std::size_t(ctrl & 0x1f) << 8;
      if (len == 7) {
        if (ip >= in_end) return false;
        len += *ip++;
      }
      if (ip >= in_end) return false;
      back += *ip++;
      len += 2;
      if (back + 1 > std::size_t(op - out)) return false;
      if (std::size_t(out_end - op) < len) return false;
      const unsigned char* ref = op - back - 1;
      if (back + 1 >= 32 && len <= 32 && out_end - op >= 32) {  // apart by 32 or more: a fixed copy
        std::memcpy(op, ref, 32);
        op += len;
      } else if (back + 1 >= len) {  // source and destination apart: one copy
        std::memcpy(op, ref, len);
        op += len;
      } else {
        // Overlapping (a run of a short pattern, e.g. the NaN coordinates of invalid pixels): copies of the
        // bytes from ref, each as long as the distance so far, which doubles every time.
        unsigned char* const end = op + len;
        while (op < end) {
          const std::size_t chunk = std::min<std::size_t>(std::size_t(end - op), std::size_t(op - ref));
          std::memcpy(op, ref, chunk);
          op += chunk;
        }
      }
    }
  }
  return op == out_end;
}

namespace {
// The compressor, with positions of type Pos in its hash table (-1 as Pos: no entry yet). 32-bit positions
// halve the table (256 KiB, it stays in cache) for every input below 4 GiB; the output is the same.
template <class Pos>
std::string lzfCompressWith(const unsigned char* in, std::size_t n, std::vector<Pos>& table) {
  constexpr std::size_t kMaxOff = 1 << 13;
  constexpr std::size_t kMaxRef = (1 << 8) + (1 << 3);  // 264
  constexpr int kHashBits = 16;
  constexpr Pos kNone = Pos(-1);
  table.assign(std::size_t(1) << kHashBits, kNone);
  std::string out;
  out.reserve(n + n / 32 + 16);
  std::size_t lit_start = 0;  // start of the pending literal run
  auto flushLiterals = [&](std::size_t end) {
    while (lit_start < end) {
      const std::size_t len = std::min<std::size_t>(32, end - lit_start);
      out.push_back(static_cast<char>(len - 1));
      out.append(reinterpret_cast<const char*>(in + lit_start), len);
      lit_start += len;
    }
  };
  // The three bytes at k as one little-endian word (a 4-byte load, so k + 3 < n); matches are searched
  // while a fourth byte exists, the last three bytes are literals.
  auto tri = [in](std::size_t k) {
    std::uint32_t x;
    std::memcpy(&x, in + k, 4);
#if defined(__BYTE_ORDER__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
    return x >> 8;
#else
    return x & 0xffffffu;
#endif
  };
  std::size_t i = 0;
  while (i + 3 < n) {
    const std::uint32_t v = tri(i);
    const std::uint32_t h = (v * 2654435761u) >> (32 - kHashBits);
    const Pos cand_pos = table[h];
    table[h] = static_cast<Pos>(i);
    const std::size_t cand = std::size_t(cand_pos);
    if (cand_pos != kNone && i - cand <= kMaxOff && tri(cand) == v) {
      std::size_t len = 3;
      const std::size_t max_len = std::min(kMaxRef, n - i);
#if defined(__GNUC__) && __BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__
      // Eight bytes at a time: the first differing byte is the lowest set byte of the XOR.
      while (len + 8 <= max_len) {
        std::uint64_t a, b;
        std::memcpy(&a, in + cand + len, 8);
        std::memcpy(&b, in + i + len, 8);
        if (a != b) {
          len += std::size_t(__builtin_ctzll(a ^ b)) / 8;
          break;
        }
        len += 8;
      }
#endif
      while (len < max_len && in[cand + len] == in[i + len]) ++len;
      flushLiterals(i);
      const std::size_t off = i - cand - 1;
      const std::size_t l = len - 2;
      if (l < 7) {
        out.push_back(static_cast<char>((l << 5) | (off >> 8)));
      } else {
        out.push_back(static_cast<char>((7 << 5) | (off >> 8)));
        out.push_back(static_cast<char>(l - 7));
      }
      out.push_back(static_cast<char>(off & 0xff));
      i += len;
      lit_start = i;
    } else {
      ++i;
    }
  }
  flushLiterals(n);
  return out;
}
}  // namespace

std::string lzfCompress(const unsigned char* in, std::size_t n) {
  if (n < std::size_t(0xffffffffu)) {
    // One table per thread, reused: no fresh 256 KiB (page faults) for every file of a batch.
    thread_local std::vector<std::uint32_t> table;
    return lzfCompressWith(in, n, table);
  }
  std::vector<std::uint64_t> table;
  return lzfCompressWith(in, n, table);
}

}  // namespace detail

namespace {

struct Field {
  std::string name;
  int size = 0;
  char type = 0;
  int count = 1;
  std::size_t offset = 0;  // byte offset within one point (binary) / first value index (ascii)
};

[[noreturn]] void fail(const std::string& src, const std::string& what) { throw IoError(src + ": " + what); }

std::vector<std::string> splitWords(const std::string& line) {
  std::vector<std::string> w;
  std::istringstream ss(line);
  std::string t;
  while (ss >> t) w.push_back(t);
  return w;
}

bool parseU64(const std::string& s, std::uint64_t& v) {
  const char* b = s.data();
  const char* e = s.data() + s.size();
  auto r = std::from_chars(b, e, v);
  return r.ec == std::errc() && r.ptr == e;
}

float readFloat(const unsigned char* p) {
  float f;
  std::memcpy(&f, p, 4);
  return f;
}
std::uint32_t readU32(const unsigned char* p) {
  std::uint32_t u;
  std::memcpy(&u, p, 4);
  return u;
}

// Parses one ascii number of the field's type into 4 raw bytes (floats keep their bit pattern, as PCL
// stores packed rgb floats).
// One value of an ascii point: values are separated by blanks within the point's line (a value never
// comes from the next line, so a short row cannot shift later values). False at the end of the line.
bool asciiValue(const char*& p, const char* end, const Field& f, std::uint32_t& bits) {
  while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
  if (p >= end || *p == '\n') return false;
  const char* tok = p;
  while (p < end && !(*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;
  std::string s(tok, p);
  if (f.type == 'F') {
    if (s.find_first_of("xX") != std::string::npos) return false;  // no hexadecimal floats
    char* stop = nullptr;
    errno = 0;
    const double d = std::strtod(s.c_str(), &stop);
    if (stop != s.c_str() + s.size()) return false;
    const float fl = static_cast<float>(d);
    std::memcpy(&bits, &fl, 4);
    return true;
  }
  if (f.type == 'U') {
    std::uint64_t v;
    if (!parseU64(s, v)) return false;
    bits = static_cast<std::uint32_t>(v);
    return true;
  }
  long long v = 0;
  auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return false;
  bits = static_cast<std::uint32_t>(v);
  return true;
}

}  // namespace

Cloud parsePcd(const std::string& bytes, const std::string& src) {
  std::vector<Field> fields;
  std::uint64_t width = 0, height = 0, points = 0;
  bool have_width = false, have_height = false, have_points = false, have_size = false, have_type = false;
  bool have_count = false;
  double viewpoint[7] = {0, 0, 0, 1, 0, 0, 0};
  std::string data_kind;
  std::size_t pos = 0;
  int line_no = 0;
  while (data_kind.empty()) {
    if (pos >= bytes.size()) fail(src, "not a PCD file or header incomplete (no DATA line)");
    std::size_t eol = bytes.find('\n', pos);
    if (eol == std::string::npos) eol = bytes.size();
    if (eol - pos > 4096) fail(src, "header line " + std::to_string(line_no + 1) + " is too long (not a PCD file?)");
    std::string line = bytes.substr(pos, eol - pos);
    pos = std::min(eol + 1, bytes.size());
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    const auto w = splitWords(line);
    if (w.empty()) continue;
    const std::string& key = w[0];
    const std::string where = "header line " + std::to_string(line_no) + " (" + key + ")";
    if (key == "VERSION") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      if (!fields.empty()) fail(src, where + ": FIELDS given twice");
      if (w.size() < 2) fail(src, where + ": no field names");
      for (std::size_t i = 1; i < w.size(); ++i) {
        for (const Field& f : fields)
          if (f.name == w[i] && w[i] != "_") fail(src, where + ": field '" + w[i] + "' appears twice");
        Field f;
        f.name = w[i];
        fields.push_back(f);
      }
    } else if (key == "SIZE" || key == "TYPE" || key == "COUNT") {
      if (fields.empty()) fail(src, where + ": comes before FIELDS");
      if (w.size() != fields.size() + 1)
        fail(src, where + ": " + std::to_string(w.size() - 1) + " entries for " + std::to_string(fields.size()) +
                      " fields");
      for (std::size_t i = 0; i < fields.size(); ++i) {
        const std::string& v = w[i + 1];
        if (key == "TYPE") {
          if (v.size() != 1 || (v[0] != 'F' && v[0] != 'U' && v[0] != 'I'))
            fail(src, where + ": type '" + v + "' of field " + fields[i].name + " (must be F, U or I)");
          fields[i].type = v[0];
        } else {
          std::uint64_t n = 0;
          if (!parseU64(v, n)) fail(src, where + ": '" + v + "' is not a non-negative integer");
          if (key == "SIZE") {
            if (n != 1 && n != 2 && n != 4 && n != 8)
              fail(src, where + ": size " + v + " of field " + fields[i].name + " (must be 1, 2, 4 or 8)");
            fields[i].size = static_cast<int>(n);
          } else {
            if (n < 1 || n > 1 << 20) fail(src, where + ": count " + v + " of field " + fields[i].name + " (must be 1..2^20)");
            fields[i].count = static_cast<int>(n);
          }
        }
      }
      (key == "SIZE" ? have_size : key == "TYPE" ? have_type : have_count) = true;
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      std::uint64_t n = 0;
      if (w.size() != 2 || !parseU64(w[1], n)) fail(src, where + ": expects one non-negative integer");
      if (n > (std::uint64_t(1) << 31)) fail(src, where + ": " + w[1] + " is implausibly large");
      if (key == "WIDTH") width = n, have_width = true;
      if (key == "HEIGHT") height = n, have_height = true;
      if (key == "POINTS") points = n, have_points = true;
    } else if (key == "VIEWPOINT") {
      if (w.size() != 8) fail(src, where + ": expects 7 numbers");
      for (int k = 0; k < 7; ++k) {
        char* stop = nullptr;
        viewpoint[k] = std::strtod(w[k + 1].c_str(), &stop);
        if (*stop != '\0' || !std::isfinite(viewpoint[k])) fail(src, where + ": '" + w[k + 1] + "' is not a number");
      }
    } else if (key == "DATA") {
      if (w.size() != 2) fail(src, where + ": expects one encoding");
      PcdEncoding named{};
      if (!tryParseEnum(w[1], named))
        fail(src, where + ": unknown encoding '" + w[1] + "' (" + enumChoices<PcdEncoding>() + ")");
      data_kind = w[1];
    } else {
      fail(src, where + ": unknown header key (not a PCD file?)");
    }
  }
  if (fields.empty()) fail(src, "header has no FIELDS");
  if (!have_size || !have_type) fail(src, "header lacks SIZE or TYPE");
  (void)have_count;
  if (!have_width) fail(src, "header has no WIDTH");
  if (!have_height) height = 1;
  if (!have_points) points = width * height;
  if (width * height != points)
    fail(src, "WIDTH x HEIGHT = " + std::to_string(width) + " x " + std::to_string(height) + " != POINTS " +
                  std::to_string(points));
  std::size_t point_size = 0, value_count = 0;
  for (Field& f : fields) {
    if (f.type == 'F' && f.size != 4 && f.size != 8) fail(src, "field " + f.name + ": type F needs size 4 or 8");
    f.offset = point_size;
    point_size += std::size_t(f.size) * f.count;
    value_count += f.count;
  }
  if (point_size > (1u << 24)) fail(src, "points of " + std::to_string(point_size) + " bytes are implausible");
  auto find = [&](const std::string& n) -> const Field* {
    for (const Field& f : fields)
      if (f.name == n) return &f;
    return nullptr;
  };
  const Field* fx = find("x");
  const Field* fy = find("y");
  const Field* fz = find("z");
  for (const Field* f : {fx, fy, fz}) {
    (void)f;
  }
  if (!fx || !fy || !fz) fail(src, "fields x, y and z are required (FIELDS lacks one)");
  for (const Field* f : {fx, fy, fz})
    if (f->type != 'F' || f->size != 4 || f->count != 1) fail(src, "field " + f->name + " must be F 4 x1");
  const Field* fc = find("rgba");
  if (!fc) fc = find("rgb");
  if (fc && (fc->size != 4 || fc->count != 1 || fc->type == 'I'))
    fail(src, "field " + fc->name + " must be a packed 4-byte F or U value");
  const Field* fl = find("label");
  if (fl && (fl->size != 4 || fl->count != 1 || fl->type == 'F')) fail(src, "field label must be U 4 or I 4");

  const std::size_t n = static_cast<std::size_t>(points);
  const std::size_t remaining = bytes.size() - pos;
  const unsigned char* data = reinterpret_cast<const unsigned char*>(bytes.data()) + pos;
  // What the points need, checked against what the file holds before anything big is allocated.
  const std::size_t need = n * point_size;
  // Memory before anything is allocated: the decompressed block (binary_compressed) and the cloud itself.
  {
    const double held = double(n) * double(sizeof(Xyz) + (fc ? 4 : 0) + (fl ? 4 : 0));
    const double block_bytes = data_kind == "binary_compressed" ? double(need) : 0.0;
    try {
      checkMemoryBudget("a cloud of " + std::to_string(n) + " points", held + block_bytes);
    } catch (const ConfigError& e) {
      fail(src, e.what());
    }
  }
  std::unique_ptr<unsigned char[]> decompressed;  // not zero-filled: LZF writes every byte or fails
  const unsigned char* block = nullptr;  // point data, binary layout
  bool soa = false;                      // binary_compressed stores each field's values contiguously

  Cloud cloud;
  if (data_kind == "binary") {
    if (remaining < need)
      fail(src, "truncated: binary data has " + std::to_string(remaining) + " bytes, header promises " +
                    std::to_string(need));
    block = data;
  } else if (data_kind == "binary_compressed") {
    if (remaining < 8) fail(src, "truncated: binary_compressed data lacks its size words");
    const std::uint32_t csize = readU32(data), usize = readU32(data + 4);
    if (usize != need)
      fail(src, "binary_compressed uncompressed size " + std::to_string(usize) + " != POINTS x point size " +
                    std::to_string(need));
    if (csize > remaining - 8)
      fail(src, "truncated: compressed block of " + std::to_string(csize) + " bytes but only " +
                    std::to_string(remaining - 8) + " in the file");
    // LZF expands at most ~88x (a 3-byte back reference yields 264 bytes): anything claiming more lies.
    if (need > std::size_t(csize) * 90 + 64)
      fail(src, "binary_compressed sizes are inconsistent (" + std::to_string(csize) + " -> " +
                    std::to_string(usize) + " bytes)");
    decompressed.reset(new unsigned char[std::max<std::size_t>(need, 1)]);
    prepareForFirstWrite(decompressed.get(), need);
    if (need > 0 && !detail::lzfDecompress(data + 8, csize, decompressed.get(), need))
      fail(src, "binary_compressed data is corrupt (LZF decompression failed)");
    block = decompressed.get();
    soa = true;
  } else {
    // ascii: every value needs at least one character and one separator.
    if (n > 0 && remaining / 2 / value_count < n)
      fail(src, "truncated: ascii data too short for " + std::to_string(n) + " points");
  }

  cloud.width = static_cast<std::uint32_t>(width);
  cloud.height = static_cast<std::uint32_t>(height);
  for (int k = 0; k < 7; ++k) cloud.viewpoint[k] = viewpoint[k];
  // The arrays' pages prepared before their first write (huge pages, mapped in one call).
  auto allocate = [n](auto& v) {
    v.reserve(n);
    prepareForFirstWrite(v.data(), n * sizeof(v[0]));
    v.resize(n);
  };
  allocate(cloud.xyz);
  if (fc) allocate(cloud.rgba);
  if (fl) allocate(cloud.label);

  if (block) {
    auto at = [&](const Field* f, std::size_t i) -> const unsigned char* {
      return soa ? block + f->offset * n + i * std::size_t(f->size) * f->count : block + i * point_size + f->offset;
    };
    for (std::size_t i = 0; i < n; ++i) {
      cloud.xyz[i] = Xyz{readFloat(at(fx, i)), readFloat(at(fy, i)), readFloat(at(fz, i))};
    }
    if (fc)
      for (std::size_t i = 0; i < n; ++i) cloud.rgba[i] = readU32(at(fc, i));
    if (fl)
      for (std::size_t i = 0; i < n; ++i) cloud.label[i] = readU32(at(fl, i));
  } else {
    const char* p = bytes.data() + pos;
    const char* end = bytes.data() + bytes.size();
    std::vector<std::uint32_t> vals(value_count);
    std::vector<std::size_t> first(fields.size());
    std::size_t k = 0;
    for (std::size_t j = 0; j < fields.size(); ++j) first[j] = k, k += fields[j].count;
    auto idx = [&](const Field* f) { return first[std::size_t(f - fields.data())]; };
    for (std::size_t i = 0; i < n; ++i) {
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n')) ++p;  // blank lines
      if (p >= end) fail(src, "truncated: ascii data has " + std::to_string(i) + " points, header promises " + std::to_string(n));
      std::size_t v = 0;
      for (const Field& f : fields)
        for (int c = 0; c < f.count; ++c, ++v)
          if (!asciiValue(p, end, f, vals[v])) {
            while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
            if (p >= end || *p == '\n')
              fail(src, "ascii point " + std::to_string(i + 1) + " has " + std::to_string(v) + " values on its line (" +
                            std::to_string(value_count) + " expected)");
            fail(src, "ascii point " + std::to_string(i + 1) + " field " + f.name + ": not a number");
          }
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
      if (p < end && *p != '\n')
        fail(src, "ascii point " + std::to_string(i + 1) + " has more than " + std::to_string(value_count) +
                      " values on its line");
      float xf, yf, zf;
      std::memcpy(&xf, &vals[idx(fx)], 4);
      std::memcpy(&yf, &vals[idx(fy)], 4);
      std::memcpy(&zf, &vals[idx(fz)], 4);
      cloud.xyz[i] = Xyz{xf, yf, zf};
      if (fc) cloud.rgba[i] = vals[idx(fc)];
      if (fl) cloud.label[i] = vals[idx(fl)];
    }
  }
  return cloud;
}

Cloud loadPcd(const std::string& path) {
  const std::string bytes = readFile(path);
  return parsePcd(bytes, path);
}

std::string encodePcd(const Cloud& c, PcdEncoding enc) {
  const std::size_t n = c.size();
  if (std::size_t(c.width) * c.height != n) throw IoError("encodePcd: width x height != number of points");
  if ((c.hasColor() && c.rgba.size() != n) || (c.hasLabel() && c.label.size() != n))
    throw IoError("encodePcd: colour or label array size != number of points");
  std::ostringstream h;
  h << "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS x y z";
  if (c.hasColor()) h << " rgba";
  if (c.hasLabel()) h << " label";
  const int nf = 3 + (c.hasColor() ? 1 : 0) + (c.hasLabel() ? 1 : 0);
  h << "\nSIZE";
  for (int i = 0; i < nf; ++i) h << " 4";
  h << "\nTYPE F F F" << (c.hasColor() ? " U" : "") << (c.hasLabel() ? " U" : "") << "\nCOUNT";
  for (int i = 0; i < nf; ++i) h << " 1";
  h << "\nWIDTH " << c.width << "\nHEIGHT " << c.height << "\nVIEWPOINT";
  h.precision(9);
  for (double v : c.viewpoint) h << ' ' << v;
  h << "\nPOINTS " << n << "\nDATA "
    << enumName(enc) << "\n";
  std::string out = h.str();
  if (enc == PcdEncoding::kAscii) {
    std::ostringstream s;
    s.precision(9);
    for (std::size_t i = 0; i < n; ++i) {
      s << c.xyz[i].x << ' ' << c.xyz[i].y << ' ' << c.xyz[i].z;
      if (c.hasColor()) s << ' ' << c.rgba[i];
      if (c.hasLabel()) s << ' ' << c.label[i];
      s << '\n';
    }
    return out + s.str();
  }
  const std::size_t ps = std::size_t(nf) * 4;
  // Every byte of the point block is written below, so it is not zero-filled first.
  const std::size_t raw_size = n * ps;
  std::unique_ptr<unsigned char[]> raw(new unsigned char[std::max<std::size_t>(raw_size, 1)]);
  auto put = [&](std::size_t off, const void* v) { std::memcpy(raw.get() + off, v, 4); };
  for (std::size_t i = 0; i < n; ++i) {
    if (enc == PcdEncoding::kBinary) {
      std::size_t o = i * ps;
      put(o, &c.xyz[i].x), put(o + 4, &c.xyz[i].y), put(o + 8, &c.xyz[i].z);
      o += 12;
      if (c.hasColor()) put(o, &c.rgba[i]), o += 4;
      if (c.hasLabel()) put(o, &c.label[i]);
    } else {  // field-major, as PCL's binary_compressed
      put(i * 4, &c.xyz[i].x), put(n * 4 + i * 4, &c.xyz[i].y), put(n * 8 + i * 4, &c.xyz[i].z);
      std::size_t f = 3;
      if (c.hasColor()) put(n * 4 * f + i * 4, &c.rgba[i]), ++f;
      if (c.hasLabel()) put(n * 4 * f + i * 4, &c.label[i]);
    }
  }
  if (enc == PcdEncoding::kBinary) return out.append(reinterpret_cast<const char*>(raw.get()), raw_size);
  if (raw_size > 0xffffffffu) throw IoError("encodePcd: " + std::to_string(n) + " points are too many for binary_compressed");
  const std::string comp = detail::lzfCompress(raw.get(), raw_size);
  const std::uint32_t cs = static_cast<std::uint32_t>(comp.size()), us = static_cast<std::uint32_t>(raw_size);
  out.append(reinterpret_cast<const char*>(&cs), 4);
  out.append(reinterpret_cast<const char*>(&us), 4);
  return out.append(comp);
}

void savePcd(const std::string& path, const Cloud& cloud, PcdEncoding encoding) {
  writeFileAtomic(path, encodePcd(cloud, encoding));
}

}  // namespace naograsp::perception
