// Pre-checks of VTK XML (.vtp .vtu) files before VTK's readers see them (avm_io_xml_check.h).
#include "avm_io_xml_check.h"

#include "avm_internal.h"

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include <lz4.h>
#include <lzma.h>
#include <zlib.h>

namespace {

// The largest number of values one array may hold under the limits: three coordinates per
// point, or a connectivity of up to eight ids (plus offsets) per cell.
uint64_t max_array_values(const AvmLimits& lim) {
  uint64_t a = lim.max_mesh_points * 3, b = lim.max_mesh_cells * 9;
  return a > b ? a : b;
}

AvmStatus fail_array_limit(AvmContext* ctx, const char* path, const char* what, unsigned long long values,
                                  const AvmLimits& lim) {
  return avm_fail(ctx, AVM_ERR_LIMIT,
                  "%s: %s declares %llu values, more than the %llu that the limits allow (3 per point of "
                  "max_mesh_points %llu, 9 per cell of max_mesh_cells %llu; raise AvmLimits.max_mesh_points / "
                  "max_mesh_cells)",
                  path, what, values, (unsigned long long)max_array_values(lim),
                  (unsigned long long)lim.max_mesh_points, (unsigned long long)lim.max_mesh_cells);
}

// Parses a decimal count; false unless the whole text is a non-negative integer.
bool parse_count(const std::string& text, unsigned long long& value) {
  if (text.empty() || text[0] == '-' || text[0] == '+') return false;
  char* end = nullptr;
  errno = 0;
  value = strtoull(text.c_str(), &end, 10);
  return !errno && end && *end == '\0';
}

// ------------------------------------------------------------------ XML

struct XmlTag {
  std::string name;  // "DataArray", "/Points", ...
  std::vector<std::pair<std::string, std::string>> attrs;
  size_t end = 0;  // offset just past '>'
  bool found(const char* key, std::string& value) const {
    for (const auto& a : attrs)
      if (a.first == key) {
        value = a.second;
        return true;
      }
    return false;
  }
};

// The tag starting at text[at] == '<' (attributes in single or double quotes).
bool parse_tag(const std::string& text, size_t at, XmlTag& tag) {
  size_t p = at + 1, n = text.size();
  tag = XmlTag();
  while (p < n && !isspace((unsigned char)text[p]) && text[p] != '>' && text[p] != '/') tag.name += text[p++];
  if (p < n && text[p] == '/' && tag.name.empty()) {  // closing tag
    tag.name = "/";
    ++p;
    while (p < n && text[p] != '>' && !isspace((unsigned char)text[p])) tag.name += text[p++];
  }
  while (p < n) {
    while (p < n && isspace((unsigned char)text[p])) ++p;
    if (p >= n) return false;
    if (text[p] == '>') {
      tag.end = p + 1;
      return true;
    }
    if (text[p] == '/' || text[p] == '?') {
      ++p;
      continue;
    }
    std::string key;
    while (p < n && text[p] != '=' && !isspace((unsigned char)text[p]) && text[p] != '>') key += text[p++];
    while (p < n && isspace((unsigned char)text[p])) ++p;
    if (p >= n || text[p] != '=') {
      if (key.empty()) return false;
      continue;
    }
    ++p;
    while (p < n && isspace((unsigned char)text[p])) ++p;
    if (p >= n || (text[p] != '"' && text[p] != '\'')) return false;
    char q = text[p++];
    size_t close = text.find(q, p);
    if (close == std::string::npos) return false;
    tag.attrs.emplace_back(key, text.substr(p, close - p));
    p = close + 1;
  }
  return false;
}

int base64_value(char c) {
  if (c >= 'A' && c <= 'Z') return c - 'A';
  if (c >= 'a' && c <= 'z') return c - 'a' + 26;
  if (c >= '0' && c <= '9') return c - '0' + 52;
  if (c == '+') return 62;
  if (c == '/') return 63;
  return -1;
}

// Decodes base64 from text[at] (skipping whitespace) until `bytes` bytes are out or the
// text stops being base64. Returns the bytes decoded; *used is how many characters.
std::string base64_decode(const std::string& text, size_t at, size_t bytes, size_t* used = nullptr) {
  std::string out;
  unsigned acc = 0;
  int bits = 0;
  size_t p = at;
  for (; p < text.size() && out.size() < bytes; ++p) {
    char c = text[p];
    if (isspace((unsigned char)c)) continue;
    if (c == '=') {  // end of one encoded unit: VTK encodes header and data separately
      acc = 0;
      bits = 0;
      continue;
    }
    int v = base64_value(c);
    if (v < 0) break;
    acc = (acc << 6) | (unsigned)v;
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += (char)((acc >> bits) & 0xff);
    }
  }
  if (used) *used = p - at;
  return out;
}

uint64_t get_word(const std::string& bytes, size_t index, unsigned size, bool big_endian) {
  uint64_t v = 0;
  for (unsigned i = 0; i < size; ++i) {
    unsigned char b = (unsigned char)bytes[index * size + (big_endian ? i : size - 1 - i)];
    v = (v << 8) | b;
  }
  return v;
}

unsigned xml_type_size(const std::string& t) {
  static const struct { const char* name; unsigned size; } types[] = {
      {"Int8", 1},   {"UInt8", 1},   {"Int16", 2},   {"UInt16", 2},  {"Int32", 4},  {"UInt32", 4},
      {"Int64", 8},  {"UInt64", 8},  {"Float32", 4}, {"Float64", 8}, {"String", 1}, {"Char", 1},
      {"Bit", 1},    {"IdType", 8}};
  for (const auto& ty : types)
    if (t == ty.name) return ty.size;
  return 0;
}

struct XmlArray {
  std::string where;  // "Points", "PointData", "Polys", ... for messages
  std::string name;
  std::string format;  // ascii, binary, appended
  unsigned word = 0;   // bytes per value
  uint64_t values = 0;  // declared (tuples x components), 0 when not declared
  uint64_t offset = 0;  // appended only
  size_t content = 0;   // inline: text offset of the content
  bool is_offsets = false;
};

// What one binary block holds, from its header; checks the header against the bytes
// available and the limits. `take(n)` returns the next n header bytes ("" when short).
struct BlockInfo {
  uint64_t total = 0;  // uncompressed bytes
  uint64_t nblocks = 0, block = 0, last = 0;
  std::vector<uint64_t> sizes;
};

template <class Take>
AvmStatus check_block_header(AvmContext* ctx, const char* path, const XmlArray& a, bool compressed, unsigned hs,
                             bool big_endian, uint64_t available, const AvmLimits& lim, Take take, BlockInfo& info) {
  const uint64_t cap = max_array_values(lim) * 8;
  std::string what = a.where + " array " + (a.name.empty() ? std::string("(unnamed)") : a.name);
  if (!compressed) {
    std::string h = take(hs);
    if (h.size() < hs)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: the binary data ends inside its size header", path, what.c_str());
    info.total = get_word(h, 0, hs, big_endian);
    if (info.total > available)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: the size header says %llu bytes but the file holds %llu: truncated",
                      path, what.c_str(), (unsigned long long)info.total, (unsigned long long)available);
    if (info.total > cap) return fail_array_limit(ctx, path, what.c_str(), info.total / (a.word ? a.word : 1), lim);
    return AVM_OK;
  }
  std::string h = take(3 * hs);
  if (h.size() < 3 * (size_t)hs)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: the data ends inside its compression header", path, what.c_str());
  info.nblocks = get_word(h, 0, hs, big_endian);
  info.block = get_word(h, 1, hs, big_endian);
  info.last = get_word(h, 2, hs, big_endian);
  if (info.nblocks > available / hs)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: a compression header of %llu blocks, more than the file holds", path,
                    what.c_str(), (unsigned long long)info.nblocks);
  if (info.block > cap || info.last > info.block || (info.nblocks > 0 && info.block == 0))
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: compression block sizes %llu / %llu are not valid (at most %llu)",
                    path, what.c_str(), (unsigned long long)info.block, (unsigned long long)info.last,
                    (unsigned long long)cap);
  if (info.nblocks > 0) {
    info.total = (info.nblocks - 1) * info.block + (info.last ? info.last : info.block);
    if (info.nblocks > cap / info.block + 1 || info.total > cap)
      return fail_array_limit(ctx, path, what.c_str(),
                              info.nblocks > cap / info.block + 1 ? UINT64_MAX : info.total / (a.word ? a.word : 1), lim);
  }
  std::string s = take((size_t)info.nblocks * hs);
  if (s.size() < (size_t)info.nblocks * hs)
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: the data ends inside its compression header", path, what.c_str());
  uint64_t sum = 0;
  for (uint64_t b = 0; b < info.nblocks; ++b) {
    uint64_t c = get_word(s, (size_t)b, hs, big_endian);
    info.sizes.push_back(c);
    sum += c < available ? c : available;
    if (c > available || sum > available)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: compressed blocks of %llu bytes, more than the file holds: truncated",
                      path, what.c_str(), (unsigned long long)(c > available ? c : sum));
  }
  return AVM_OK;
}

enum class Compressor { None, Zlib, Lz4, Lzma, Unknown };

Compressor compressor_kind(const std::string& name) {
  if (name.empty()) return Compressor::None;
  if (name == "vtkZLibDataCompressor") return Compressor::Zlib;
  if (name == "vtkLZ4DataCompressor") return Compressor::Lz4;
  if (name == "vtkLZMADataCompressor") return Compressor::Lzma;
  return Compressor::Unknown;
}

// Decompresses one block (as VTK's compressor of that kind wrote it) and keeps only its last
// `keep` bytes in tail, so a block header that declares gigabytes costs no memory: zlib and
// LZMA (an .xz stream, vtkLZMADataCompressor) are inflated in 64 KB pieces; an LZ4 block
// (vtkLZ4DataCompressor, LZ4_compress_default) cannot be, but LZ4 expands at most 255-fold,
// so its declared size is bounded by its compressed size first. False when the block does
// not decompress to `expect` bytes.
bool block_tail(Compressor kind, const char* in, size_t in_size, uint64_t expect, size_t keep,
                       std::string& tail) {
  tail.clear();
  uint64_t produced = 0;
  std::string chunk(65536, '\0');
  auto add = [&](size_t n) {
    produced += n;
    tail.append(chunk.data(), n);
    if (tail.size() > keep) tail.erase(0, tail.size() - keep);
  };
  if (kind == Compressor::Zlib) {
    z_stream z;
    memset(&z, 0, sizeof z);
    if (inflateInit(&z) != Z_OK) return false;
    z.next_in = (Bytef*)in;
    z.avail_in = (uInt)in_size;
    int r = Z_OK;
    while (r == Z_OK && produced <= expect) {
      z.next_out = (Bytef*)&chunk[0];
      z.avail_out = (uInt)chunk.size();
      r = inflate(&z, Z_NO_FLUSH);
      add(chunk.size() - z.avail_out);
      if (r == Z_BUF_ERROR && z.avail_out != 0) break;
      if (r == Z_BUF_ERROR) r = Z_OK;
    }
    inflateEnd(&z);
    return r == Z_STREAM_END && produced == expect;
  }
  if (kind == Compressor::Lzma) {
    lzma_stream z = LZMA_STREAM_INIT;
    if (lzma_stream_decoder(&z, 256u << 20, 0) != LZMA_OK) return false;
    z.next_in = (const uint8_t*)in;
    z.avail_in = in_size;
    lzma_ret r = LZMA_OK;
    while (r == LZMA_OK && produced <= expect) {
      z.next_out = (uint8_t*)&chunk[0];
      z.avail_out = chunk.size();
      r = lzma_code(&z, LZMA_FINISH);
      add(chunk.size() - z.avail_out);
      if (r == LZMA_BUF_ERROR) break;
    }
    lzma_end(&z);
    return r == LZMA_STREAM_END && produced == expect;
  }
  if (kind == Compressor::Lz4) {
    if (expect > (uint64_t)in_size * 255 + 64 || expect > (uint64_t)INT32_MAX || in_size > (size_t)INT32_MAX) return false;
    std::string out((size_t)expect, '\0');
    int n = LZ4_decompress_safe(in, &out[0], (int)in_size, (int)expect);
    if (n < 0 || (uint64_t)n != expect) return false;
    tail = out.substr(out.size() > keep ? out.size() - keep : 0);
    return true;
  }
  return false;
}

// The last value of an offsets array (the connectivity length VTK allocates), read from
// binary data at `data` (uncompressed: the raw words; compressed: the tail of the last block,
// decompressed with the file's compressor). False when it cannot be read; *corrupt is then
// set when the last block does not decompress to its declared size.
bool last_offset_value(const char* data, size_t data_size, const BlockInfo& info, Compressor kind,
                              unsigned word, bool big_endian, uint64_t& value, bool* corrupt) {
  *corrupt = false;
  if (word != 4 && word != 8) return false;
  std::string last;
  if (kind == Compressor::None) {
    if (info.total < word || data_size < info.total) return false;
    last.assign(data + (size_t)(info.total / word * word - word), word);
  } else {
    if (kind == Compressor::Unknown || info.nblocks == 0) return false;
    uint64_t start = 0;
    for (uint64_t b = 0; b + 1 < info.nblocks; ++b) start += info.sizes[(size_t)b];
    uint64_t csize = info.sizes.back();
    if (start + csize > data_size) return false;
    const uint64_t out_size = info.last ? info.last : info.block;
    std::string tail;
    if (!block_tail(kind, data + start, (size_t)csize, out_size, word, tail)) {
      *corrupt = true;
      return false;
    }
    if (out_size < word || tail.size() < word) return false;
    // the block's size need not be a whole number of words: the last whole word ends at
    // out_size / word * word, which may be before the block's end
    const uint64_t cut = out_size - out_size / word * word;
    if (cut) return false;  // a value split across blocks: left to VTK (bounded by the block sizes)
    last = tail.substr(tail.size() - word);
  }
  value = get_word(last, 0, word, big_endian);
  if (word == 8 && (value >> 63)) value = UINT64_MAX;  // negative
  if (word == 4 && (value >> 31)) value = UINT64_MAX;
  return true;
}

}  // namespace

namespace avm_vtk {

AvmStatus check_vtk_xml(AvmContext* ctx, const char* path) {
  // The same file-size cap as the legacy and PLY parsers (avm_mesh_file_byte_cap).
  char* data = nullptr;
  size_t size = 0;
  AvmStatus got = avm_read_file(ctx, path, avm_mesh_file_byte_cap(ctx), &data, &size);
  if (got != AVM_OK) return got;
  std::string text(data, size);
  free(data);
  const AvmLimits lim = avm_context_limits(ctx);
  size_t root = text.find("<VTKFile");
  if (root == std::string::npos) return AVM_OK;  // VTK says what is wrong
  XmlTag tag;
  if (!parse_tag(text, root, tag)) return AVM_OK;
  std::string header_type = "UInt32", compressor, byte_order = "LittleEndian";
  tag.found("header_type", header_type);
  tag.found("compressor", compressor);
  tag.found("byte_order", byte_order);
  if (header_type != "UInt32" && header_type != "UInt64")
    return avm_fail(ctx, AVM_ERR_FORMAT, "%s: VTKFile header_type '%.20s' is not UInt32 or UInt64", path,
                    header_type.c_str());
  const unsigned hs = header_type == "UInt64" ? 8 : 4;
  const bool compressed = !compressor.empty();
  const Compressor kind = compressor_kind(compressor);
  if (kind == Compressor::Unknown)
    return avm_fail(ctx, AVM_ERR_FORMAT,
                    "%s: VTKFile compressor '%.40s' is not vtkZLibDataCompressor, vtkLZ4DataCompressor or "
                    "vtkLZMADataCompressor",
                    path, compressor.c_str());
  const bool big_endian = byte_order == "BigEndian";
  size_t appended_tag = text.find("<AppendedData", root);
  const size_t scan_end = appended_tag == std::string::npos ? text.size() : appended_tag;

  std::vector<XmlArray> arrays;
  std::string section;
  uint64_t points = 0, cells = 0, total_points = 0, total_cells = 0;
  for (size_t at = text.find('<', tag.end); at < scan_end; at = text.find('<', at + 1)) {
    if (text.compare(at, 4, "<!--") == 0) {
      size_t close = text.find("-->", at);
      if (close == std::string::npos) break;
      at = close;
      continue;
    }
    if (!parse_tag(text, at, tag)) break;
    const std::string& n = tag.name;
    if (n == "Piece") {
      points = cells = 0;
      std::string v;
      for (const char* key : {"NumberOfPoints", "NumberOfVerts", "NumberOfLines", "NumberOfStrips", "NumberOfPolys",
                              "NumberOfCells"}) {
        unsigned long long count = 0;
        if (!tag.found(key, v)) continue;
        if (!parse_count(v, count))
          return avm_fail(ctx, AVM_ERR_FORMAT, "%s: Piece %s=\"%.20s\" is not a count", path, key, v.c_str());
        bool is_points = strcmp(key, "NumberOfPoints") == 0;
        uint64_t limit = is_points ? lim.max_mesh_points : lim.max_mesh_cells;
        if (count > limit)
          return avm_fail(ctx, AVM_ERR_LIMIT, "%s: Piece %s=%llu exceeds the limit of %llu (raise AvmLimits.%s)", path,
                          key, count, (unsigned long long)limit, is_points ? "max_mesh_points" : "max_mesh_cells");
        if (is_points) points = count;
        else if (count > cells) cells = count;
      }
      total_points += points;
      total_cells += cells;
      if (total_points > lim.max_mesh_points || total_cells > lim.max_mesh_cells)
        return avm_fail(ctx, AVM_ERR_LIMIT,
                        "%s: the pieces hold %llu points and %llu cells, more than the limits of %llu / %llu "
                        "(raise AvmLimits.max_mesh_points / max_mesh_cells)",
                        path, (unsigned long long)total_points, (unsigned long long)total_cells,
                        (unsigned long long)lim.max_mesh_points, (unsigned long long)lim.max_mesh_cells);
      continue;
    }
    if (n == "Points" || n == "PointData" || n == "CellData" || n == "FieldData" || n == "Polys" || n == "Verts" ||
        n == "Lines" || n == "Strips" || n == "Cells") {
      section = n;
      continue;
    }
    if (n != "DataArray" && n != "Array") continue;
    XmlArray a;
    a.where = section.empty() ? std::string("top-level") : section;
    tag.found("Name", a.name);
    std::string type, v;
    tag.found("type", type);
    a.word = xml_type_size(type);
    if (!a.word)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s array %.40s has type '%.20s', not a VTK XML type", path,
                      a.where.c_str(), a.name.c_str(), type.c_str());
    unsigned long long comps = 1, tuples = 0;
    if (tag.found("NumberOfComponents", v) && (!parse_count(v, comps) || comps == 0 || comps > 1024))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s array %.40s has NumberOfComponents=\"%.20s\" (1..1024 expected)",
                      path, a.where.c_str(), a.name.c_str(), v.c_str());
    if (section == "Points" && comps != 3)
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: the Points array has %llu components, not 3", path, comps);
    bool has_tuples = tag.found("NumberOfTuples", v);
    if (has_tuples && !parse_count(v, tuples))
      return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s array %.40s has NumberOfTuples=\"%.20s\", not a count", path,
                      a.where.c_str(), a.name.c_str(), v.c_str());
    if (!has_tuples) tuples = section == "Points" || section == "PointData" ? points : cells;
    std::string what = a.where + " array " + a.name;
    if (tuples > max_array_values(lim) / comps)
      return fail_array_limit(ctx, path, what.c_str(), tuples > UINT64_MAX / comps ? UINT64_MAX : tuples * comps, lim);
    a.values = tuples * comps;
    a.is_offsets = a.name == "offsets" && (section == "Polys" || section == "Verts" || section == "Lines" ||
                                           section == "Strips" || section == "Cells");
    a.format = "ascii";
    tag.found("format", a.format);
    a.content = tag.end;
    if (a.format == "appended") {
      unsigned long long off = 0;
      if (!tag.found("offset", v) || !parse_count(v, off))
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: appended %s has no valid offset", path, what.c_str());
      a.offset = off;
    }
    arrays.push_back(a);
  }

  // Appended data: raw bytes after '_' (or base64 text).
  size_t data_start = std::string::npos;
  bool appended_base64 = false;
  if (appended_tag != std::string::npos && parse_tag(text, appended_tag, tag)) {
    std::string encoding = "raw";
    tag.found("encoding", encoding);
    appended_base64 = encoding == "base64";
    size_t u = text.find('_', tag.end);
    if (u != std::string::npos) data_start = u + 1;
  }
  for (const XmlArray& a : arrays) {
    if (a.format != "binary" && a.format != "appended") continue;
    std::string what = a.where + " array " + a.name;
    size_t pos;
    bool base64;
    if (a.format == "binary") {
      pos = a.content;
      base64 = true;
    } else {
      if (data_start == std::string::npos)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s is appended but the file has no AppendedData", path, what.c_str());
      if (a.offset > text.size() - data_start)
        return avm_fail(ctx, AVM_ERR_FORMAT, "%s: %s: appended offset %llu is past the end of the file", path,
                        what.c_str(), (unsigned long long)a.offset);
      pos = data_start + (size_t)a.offset;
      base64 = appended_base64;
    }
    // The header is read from raw bytes, or decoded from base64 (VTK encodes it as its own unit).
    std::string decoded;
    size_t cursor = 0;
    if (base64) {
      size_t limit_chars = text.size() - pos;
      size_t end = text.find('<', pos);
      if (a.format == "binary" && end != std::string::npos) limit_chars = end - pos;
      decoded = base64_decode(text.substr(pos, limit_chars), 0, (size_t)-1);
    }
    const uint64_t available = base64 ? decoded.size() : text.size() - pos;
    auto take = [&](size_t n) -> std::string {
      std::string out;
      if (base64) {
        if (cursor + n <= decoded.size()) out = decoded.substr(cursor, n);
      } else if (pos + cursor + n <= text.size()) {
        out = text.substr(pos + cursor, n);
      }
      cursor += n;
      return out;
    };
    BlockInfo info;
    AvmStatus st = check_block_header(ctx, path, a, compressed, hs, big_endian, available, lim, take, info);
    if (st != AVM_OK) return st;
    if (a.is_offsets && a.word >= 4) {
      const std::string& source = base64 ? decoded : text;
      size_t from = (base64 ? 0 : pos) + cursor;
      if (from > source.size()) from = source.size();
      uint64_t last = 0;
      bool corrupt = false;
      bool read = last_offset_value(source.data() + from, source.size() - from, info, kind, a.word, big_endian, last,
                                    &corrupt);
      if (corrupt)
        return avm_fail(ctx, AVM_ERR_FORMAT,
                        "%s: %s connectivity offsets: the last compressed block does not decompress to the %llu bytes "
                        "its header declares",
                        path, a.where.c_str(), (unsigned long long)(info.last ? info.last : info.block));
      if (read && last > max_array_values(lim))
        return fail_array_limit(ctx, path, (a.where + " connectivity (the last offset)").c_str(), last, lim);
    }
  }
  // ASCII offsets: the last number is the connectivity length.
  for (const XmlArray& a : arrays) {
    if (!a.is_offsets || a.format != "ascii") continue;
    size_t end = text.find('<', a.content);
    if (end == std::string::npos) continue;
    size_t e = end;
    while (e > a.content && isspace((unsigned char)text[e - 1])) --e;
    size_t b = e;
    while (b > a.content && !isspace((unsigned char)text[b - 1])) --b;
    unsigned long long last = 0;
    if (b < e && parse_count(text.substr(b, e - b), last) && last > max_array_values(lim))
      return fail_array_limit(ctx, path, (a.where + " connectivity (the last offset)").c_str(), last, lim);
  }
  return AVM_OK;
}

}  // namespace avm_vtk
