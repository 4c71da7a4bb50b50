// Animated GIF89a, written by hand (GIF89a spec, https://www.w3.org/Graphics/GIF/spec-gif89a.txt):
// one global palette, a NETSCAPE2.0 block to loop forever, and per frame a Graphic Control
// Extension (the delay) and an LZW-coded image of the rectangle that changed. Everything is a
// function of the pixels alone (sorted colours, stable splits), so same frames give same bytes.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string_view>
#include <unordered_map>

#include "sim/render.h"

namespace skl::sim {

namespace {

using Packed = std::uint32_t;  // 0xRRGGBB
Packed pack(const std::uint8_t* p) { return (Packed{p[0]} << 16) | (Packed{p[1]} << 8) | p[2]; }
int channel(Packed c, int i) { return static_cast<int>((c >> (16 - 8 * i)) & 0xff); }

struct Weighted {
  Packed color;
  std::uint64_t count;
};

// Median cut over the distinct colours (sorted, weighted by pixel count) into at most `n` boxes;
// each box's weighted mean is a palette entry.
std::vector<Packed> median_cut(std::vector<Weighted> colors, size_t n) {
  struct Box {
    size_t begin, end;
    int channel, range;  // the widest channel and its range
  };
  auto make_box = [&colors](size_t begin, size_t end) {
    Box b{begin, end, 0, -1};
    for (int c = 0; c < 3; ++c) {
      int lo = 255, hi = 0;
      for (size_t i = begin; i < end; ++i) lo = std::min(lo, channel(colors[i].color, c)), hi = std::max(hi, channel(colors[i].color, c));
      if (hi - lo > b.range) b.channel = c, b.range = hi - lo;
    }
    return b;
  };
  std::vector<Box> boxes = {make_box(0, colors.size())};
  while (boxes.size() < n) {
    size_t pick = boxes.size();
    for (size_t i = 0; i < boxes.size(); ++i)
      if (boxes[i].end - boxes[i].begin >= 2 && boxes[i].range > 0 && (pick == boxes.size() || boxes[i].range > boxes[pick].range))
        pick = i;
    if (pick == boxes.size()) break;
    Box b = boxes[pick];
    int c = b.channel;
    std::sort(colors.begin() + b.begin, colors.begin() + b.end, [c](const Weighted& x, const Weighted& y) {
      int cx = channel(x.color, c), cy = channel(y.color, c);
      return cx != cy ? cx < cy : x.color < y.color;  // a total order: the sort's result is unique
    });
    std::uint64_t total = 0, run = 0;
    for (size_t i = b.begin; i < b.end; ++i) total += colors[i].count;
    size_t split = b.begin + 1;
    for (size_t i = b.begin; i < b.end; ++i) {
      run += colors[i].count;
      if (2 * run >= total) {
        split = std::clamp(i + 1, b.begin + 1, b.end - 1);
        break;
      }
    }
    boxes[pick] = make_box(b.begin, split);
    boxes.push_back(make_box(split, b.end));
  }
  std::vector<Packed> palette;
  for (const Box& b : boxes) {
    std::uint64_t sum[3] = {0, 0, 0}, total = 0;
    for (size_t i = b.begin; i < b.end; ++i) {
      for (int c = 0; c < 3; ++c) sum[c] += colors[i].count * static_cast<std::uint64_t>(channel(colors[i].color, c));
      total += colors[i].count;
    }
    Packed p = 0;
    for (int c = 0; c < 3; ++c) p = (p << 8) | static_cast<Packed>((sum[c] + total / 2) / total);
    palette.push_back(p);
  }
  std::sort(palette.begin(), palette.end());
  palette.erase(std::unique(palette.begin(), palette.end()), palette.end());
  return palette;
}

size_t nearest(const std::vector<Packed>& palette, Packed c) {
  size_t best = 0;
  int best_d = 1 << 30;
  for (size_t i = 0; i < palette.size(); ++i) {
    int d = 0;
    for (int k = 0; k < 3; ++k) {
      int e = channel(palette[i], k) - channel(c, k);
      d += e * e;
    }
    if (d < best_d) best = i, best_d = d;  // ties go to the lowest index
  }
  return best;
}

// LSB-first code packer into GIF data sub-blocks (at most 255 bytes each, a 0 block ends them).
class CodeWriter {
 public:
  explicit CodeWriter(std::vector<std::uint8_t>& out) : m_out(out) {}
  void put(unsigned code, int bits) {
    m_acc |= static_cast<std::uint64_t>(code) << m_bits;
    m_bits += bits;
    while (m_bits >= 8) {
      byte(static_cast<std::uint8_t>(m_acc & 0xff));
      m_acc >>= 8;
      m_bits -= 8;
    }
  }
  void finish() {
    if (m_bits > 0) byte(static_cast<std::uint8_t>(m_acc & 0xff));
    m_acc = 0, m_bits = 0;
    flush_block();
    m_out.push_back(0);
  }

 private:
  void byte(std::uint8_t b) {
    m_block[m_size++] = b;
    if (m_size == 255) flush_block();
  }
  void flush_block() {
    if (m_size == 0) return;
    m_out.push_back(static_cast<std::uint8_t>(m_size));
    m_out.insert(m_out.end(), m_block, m_block + m_size);
    m_size = 0;
  }
  std::vector<std::uint8_t>& m_out;
  std::uint64_t m_acc = 0;
  int m_bits = 0;
  std::uint8_t m_block[255];
  size_t m_size = 0;
};

constexpr int k_max_code = 4095;  // codes are at most 12 bits

// LZW of the indices in the rectangle (x0, y0, w, h) of a (stride-wide) index picture.
// `dict` is (4096 x 2^min_code_size) zeros on entry and on return: code of prefix + index.
void lzw(const std::vector<std::uint8_t>& indices, int stride, int x0, int y0, int w, int h, int min_code_size,
         std::vector<std::uint16_t>& dict, std::vector<std::uint8_t>& out) {
  const unsigned clear = 1u << min_code_size, eoi = clear + 1;
  const size_t row = size_t{1} << min_code_size;
  std::vector<size_t> used;  // dict slots set since the last clear, to reset only those
  used.reserve(k_max_code + 1);
  unsigned next = clear + 2;
  int code_size = min_code_size + 1;
  CodeWriter writer(out);
  out.push_back(static_cast<std::uint8_t>(min_code_size));
  writer.put(clear, code_size);
  unsigned prefix = indices[static_cast<size_t>(y0) * stride + x0];
  bool first = true;
  for (int y = y0; y < y0 + h; ++y) {
    const std::uint8_t* p = indices.data() + static_cast<size_t>(y) * stride;
    for (int x = x0; x < x0 + w; ++x) {
      if (first) {
        first = false;
        continue;
      }
      unsigned k = p[x];
      size_t slot = prefix * row + k;
      if (dict[slot] != 0) {
        prefix = dict[slot];
        continue;
      }
      writer.put(prefix, code_size);
      dict[slot] = static_cast<std::uint16_t>(next);
      used.push_back(slot);
      // The decoder is one entry behind; it widens its codes when the code just defined here
      // could come next, i.e. when `next` no longer fits.
      if (next == (1u << code_size) && code_size < 12) ++code_size;
      if (++next > k_max_code) {
        writer.put(clear, code_size);
        for (size_t s : used) dict[s] = 0;
        used.clear();
        next = clear + 2;
        code_size = min_code_size + 1;
      }
      prefix = k;
    }
  }
  writer.put(prefix, code_size);
  // The decoder defines one more entry on reading that last code, and may widen before EOI.
  if (next == (1u << code_size) && code_size < 12) ++code_size;
  writer.put(eoi, code_size);
  writer.finish();
  for (size_t s : used) dict[s] = 0;
}

// Byte by byte: GCC 12 warns falsely (-Wstringop-overflow) on vector::insert of a char range.
void put_text(std::vector<std::uint8_t>& out, std::string_view text) {
  for (char c : text) out.push_back(static_cast<std::uint8_t>(c));
}

void put16(std::vector<std::uint8_t>& out, unsigned v) {
  out.push_back(static_cast<std::uint8_t>(v & 0xff));
  out.push_back(static_cast<std::uint8_t>((v >> 8) & 0xff));
}

}  // namespace

Result<std::vector<std::uint8_t>> encode_gif(const std::vector<Image>& frames, double frame_delay_sec) {
  if (frames.empty()) return Error::invalid("an animation needs at least one frame");
  const int width = frames[0].width, height = frames[0].height;
  if (width <= 0 || height <= 0) return Error::invalid("the pictures are empty");
  if (width > 65535 || height > 65535) return Error::invalid("pictures larger than 65535 pixels do not fit a GIF");
  const size_t n_pixels = static_cast<size_t>(width) * height;
  for (size_t i = 0; i < frames.size(); ++i)
    if (frames[i].width != width || frames[i].height != height || frames[i].rgb.size() != n_pixels * 3)
      return Error::invalid("frame " + std::to_string(i) + " is not " + std::to_string(width) + "x" +
                            std::to_string(height) + " like the first");

  // Colour histogram. Rendered frames are flat-shaded, so runs of one colour are long and the
  // last-colour check saves most of the hash lookups.
  std::unordered_map<Packed, std::uint64_t> histogram;
  for (const Image& f : frames) {
    Packed last = pack(f.rgb.data());
    std::uint64_t run = 0;
    for (size_t i = 0; i < n_pixels; ++i) {
      Packed c = pack(f.rgb.data() + i * 3);
      if (c != last) {
        histogram[last] += run;
        last = c, run = 0;
      }
      ++run;
    }
    histogram[last] += run;
  }
  std::vector<Weighted> colors;
  colors.reserve(histogram.size());
  for (const auto& [c, n] : histogram) colors.push_back({c, n});
  std::sort(colors.begin(), colors.end(), [](const Weighted& a, const Weighted& b) { return a.color < b.color; });
  std::vector<Packed> palette;
  if (colors.size() <= 256) {
    for (const auto& c : colors) palette.push_back(c.color);
  } else {
    palette = median_cut(colors, 256);
  }
  std::unordered_map<Packed, std::uint8_t> index_of;
  index_of.reserve(colors.size());
  for (const auto& c : colors) index_of[c.color] = static_cast<std::uint8_t>(nearest(palette, c.color));

  int table_bits = 1;  // the colour table has 2^table_bits entries
  while ((size_t{1} << table_bits) < palette.size()) ++table_bits;
  const int min_code_size = std::max(2, table_bits);

  std::vector<std::uint8_t> out;
  put_text(out, "GIF89a");
  put16(out, static_cast<unsigned>(width));
  put16(out, static_cast<unsigned>(height));
  // Global colour table present, 8 bits per primary, not sorted, its size.
  out.push_back(static_cast<std::uint8_t>(0x80 | (7 << 4) | (table_bits - 1)));
  out.push_back(0);  // background colour index
  out.push_back(0);  // pixel aspect ratio: not given
  for (size_t i = 0; i < (size_t{1} << table_bits); ++i) {
    Packed c = i < palette.size() ? palette[i] : 0;
    for (int k = 0; k < 3; ++k) out.push_back(static_cast<std::uint8_t>(channel(c, k)));
  }
  // NETSCAPE2.0 application extension: loop count 0 = forever.
  out.insert(out.end(), {0x21, 0xff, 0x0b});
  put_text(out, "NETSCAPE2.0");
  out.insert(out.end(), {0x03, 0x01, 0x00, 0x00, 0x00});

  // 1/100 s units. (Browsers show delays under 2 as 10; that is the caller's choice to make.)
  const double delay = std::isfinite(frame_delay_sec) ? std::clamp(frame_delay_sec * 100, 0.0, 65535.0) : 0.0;
  const auto delay_cs = static_cast<unsigned>(std::lround(delay));
  std::vector<std::uint16_t> dict((k_max_code + 1) * (size_t{1} << min_code_size), 0);
  std::vector<std::uint8_t> indices(n_pixels), previous;
  for (size_t f = 0; f < frames.size(); ++f) {
    const std::uint8_t* rgb = frames[f].rgb.data();
    Packed last = pack(rgb);
    std::uint8_t last_index = index_of.at(last);
    for (size_t i = 0; i < n_pixels; ++i) {
      Packed c = pack(rgb + i * 3);
      if (c != last) last = c, last_index = index_of.at(c);
      indices[i] = last_index;
    }
    // Frames after the first keep the previous one (disposal "do not dispose") and store only
    // the bounding rectangle of the pixels that changed; a frame that changed nothing stores
    // one unchanged pixel, as a frame needs an image.
    int x0 = 0, y0 = 0, x1 = width - 1, y1 = height - 1;
    if (f > 0) {
      x0 = width, y0 = height, x1 = -1, y1 = -1;
      for (int y = 0; y < height; ++y) {
        const size_t r = static_cast<size_t>(y) * width;
        for (int x = 0; x < width; ++x)
          if (indices[r + x] != previous[r + x]) {
            x0 = std::min(x0, x), x1 = std::max(x1, x);
            y0 = std::min(y0, y), y1 = std::max(y1, y);
          }
      }
      if (x1 < 0) x0 = y0 = x1 = y1 = 0;
    }
    // Graphic Control Extension: disposal 1 (do not dispose), no transparency, the delay.
    out.insert(out.end(), {0x21, 0xf9, 0x04, 0x04});
    put16(out, delay_cs);
    out.insert(out.end(), {0x00, 0x00});
    // Image descriptor: the rectangle, no local colour table, not interlaced.
    out.push_back(0x2c);
    put16(out, static_cast<unsigned>(x0));
    put16(out, static_cast<unsigned>(y0));
    put16(out, static_cast<unsigned>(x1 - x0 + 1));
    put16(out, static_cast<unsigned>(y1 - y0 + 1));
    out.push_back(0x00);
    lzw(indices, width, x0, y0, x1 - x0 + 1, y1 - y0 + 1, min_code_size, dict, out);
    std::swap(previous, indices);
    indices.resize(n_pixels);
  }
  out.push_back(0x3b);  // trailer
  return out;
}

}  // namespace skl::sim
