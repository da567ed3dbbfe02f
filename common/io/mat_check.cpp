#include "io/mat_check.h"

#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>
#include <vector>

#include "core/errors.h"

namespace ase {

namespace {

// Level-5 data types and array classes (MAT-File Format, Tables 1-1, 1-3).
constexpr uint32_t kMiInt8 = 1, kMiInt32 = 5, kMiUint32 = 6, kMiMatrix = 14, kMiCompressed = 15;
constexpr uint32_t kCell = 1, kStruct = 2, kObject = 3, kChar = 4, kSparse = 5;
constexpr int kMaxRank = 32, kMaxDepth = 16;
constexpr uint32_t kMaxNameBytes = 4096;
// Enough of a compressed matrix for its flags, dimensions, name and the tag
// of its first data subelement (rank <= 32, name <= 4096).
constexpr size_t kHeaderPrefix = 8192;

/// Bytes of the stored type t, 0 for a type that holds no numbers.
uint32_t type_size(uint32_t t) {
  switch (t) {
    case 1: case 2: case 16: return 1;     // miINT8, miUINT8, miUTF8
    case 3: case 4: case 17: return 2;     // miINT16, miUINT16, miUTF16
    case 5: case 6: case 7: case 18: return 4;  // miINT32, miUINT32, miSINGLE, miUTF32
    case 9: case 12: case 13: return 8;    // miDOUBLE, miINT64, miUINT64
    default: return 0;
  }
}

size_t pad8(size_t n) { return (n + 7) & ~size_t{7}; }

/// Classes whose elements matio walks when it reads a variable's info.
bool is_container(uint32_t cls) { return cls == kCell || cls == kStruct || cls == kObject; }

class Refusal {
 public:
  Refusal(const std::string& fn, const std::string& path) : prefix_(fn + ": " + path + ": ") {}
  [[noreturn]] void operator()(const std::string& what) const {
    throw InvalidInput(prefix_ + what + " (a damaged or hostile MAT-file; refused before it is read)");
  }

 private:
  std::string prefix_;
};

/// A level-5 element's content: `n` bytes visible of the `declared` its tag
/// gives (fewer for the headers of a large matrix, or the prefix of a
/// compressed one).
struct Bytes {
  const uint8_t* p;
  size_t n;
  uint64_t declared;
  bool swap;
  bool compressed = false;
  bool complete() const { return n == declared; }
  bool visible(size_t at, size_t len) const { return at <= n && len <= n - at; }
};

struct Tag {
  uint32_t type = 0;
  uint32_t nbytes = 0;
  size_t data = 0;  // offset of the data
  size_t next = 0;  // offset of the next element
};

class Walker {
 public:
  explicit Walker(const Refusal& refuse) : refuse_(refuse) {}

  uint32_t u32(const Bytes& b, size_t at) const {
    uint32_t v;
    std::memcpy(&v, b.p + at, 4);
    return b.swap ? __builtin_bswap32(v) : v;
  }

  /// The tag at `at` (the small data element format too). Refuses one whose
  /// data runs past its container's declared end; returns false when the
  /// tag itself is not among the visible bytes.
  bool tag(const Bytes& b, size_t at, const std::string& where, Tag* t) const {
    if (at + 8 > b.declared) {
      refuse_(where + ": its tag runs past the " + std::to_string(b.declared) + " bytes that hold it");
    }
    if (!b.visible(at, 8)) return false;
    const uint32_t first = u32(b, at);
    if ((first >> 16) != 0) {  // small data element: 2-byte type, 2-byte count, 4 bytes of data
      t->type = first & 0xffff;
      t->nbytes = first >> 16;
      if (t->nbytes > 4) {
        refuse_(where + ": a small data element declares " + std::to_string(t->nbytes) + " bytes (at most 4)");
      }
      t->data = at + 4;
      t->next = at + 8;
      return true;
    }
    t->type = first;
    t->nbytes = u32(b, at + 4);
    t->data = at + 8;
    t->next = t->data + pad8(t->nbytes);
    if (t->data + uint64_t{t->nbytes} > b.declared) {
      refuse_(where + " declares " + std::to_string(t->nbytes) + " bytes; " + std::to_string(b.declared - t->data) +
              " hold it");
    }
    return true;
  }

  /// The content of a miMATRIX element (after its tag).
  void matrix(const Bytes& b, const std::string& where, int depth) const {
    if (depth > kMaxDepth) refuse_(where + ": cells or structs nested deeper than " + std::to_string(kMaxDepth));
    if (b.declared == 0) {
      // An empty cell element holds nothing. A variable of 0 bytes has no
      // name; matio reads its headers from the bytes after it all the same
      // (fuzz_mat_files: a 3.6 GB calloc from them).
      if (depth == 0) refuse_(where + ": a matrix element of 0 bytes (a variable has at least its headers)");
      return;
    }
    Tag flags, dims, name;
    if (!tag(b, 0, where + " (array flags)", &flags)) return;
    if (flags.type != kMiUint32 || flags.nbytes != 8) refuse_(where + ": its array flags are not 8 bytes of miUINT32");
    if (!b.visible(flags.data, 8)) return;
    const uint32_t cls = u32(b, flags.data) & 0xff;
    const uint32_t nzmax = u32(b, flags.data + 4);
    if (!tag(b, flags.next, where + " (dimensions)", &dims)) return;
    if (dims.type != kMiInt32 || dims.nbytes % 4 != 0) refuse_(where + ": its dimensions are not miINT32");
    const uint32_t rank = dims.nbytes / 4;
    if (rank < 2 || rank > kMaxRank) {
      refuse_(where + " declares " + std::to_string(rank) + " dimensions (2 to " + std::to_string(kMaxRank) + " read)");
    }
    if (!b.visible(dims.data, dims.nbytes)) return;
    uint64_t count = 1;
    std::vector<uint64_t> extents;
    for (uint32_t d = 0; d < rank; ++d) {
      extents.push_back(u32(b, dims.data + 4 * d));
      if (extents.back() > 0x7fffffffu) refuse_(where + ": a negative dimension");
      count = std::min<uint64_t>(count * extents.back(), uint64_t{1} << 62);
    }
    if (!tag(b, dims.next, where + " (name)", &name)) return;
    if (name.type != kMiInt8 || name.nbytes > kMaxNameBytes) {
      refuse_(where + ": its name is not miINT8 of at most " + std::to_string(kMaxNameBytes) + " bytes");
    }
    if (!b.visible(name.data, name.nbytes)) return;
    const std::string named =
        depth == 0 && name.nbytes > 0
            ? "variable '" + std::string(reinterpret_cast<const char*>(b.p + name.data), name.nbytes) + "'"
            : where;
    size_t at = name.next;
    if (is_container(cls)) {
      if (!b.complete()) refuse_(named + ": a cell, struct or object that could not be read whole");
      uint64_t fields = 1;
      if (cls == kObject) {
        Tag class_name;
        tag(b, at, named + " (class name)", &class_name);
        at = class_name.next;
      }
      if (cls != kCell) {
        Tag length, names;
        tag(b, at, named + " (field name length)", &length);
        const uint32_t l = length.nbytes == 4 ? u32(b, length.data) : 0;
        if (l == 0 || l > kMaxNameBytes) refuse_(named + ": a field name length of " + std::to_string(l));
        tag(b, length.next, named + " (field names)", &names);
        fields = names.nbytes / l;
        at = names.next;
      }
      const uint64_t elements = count * fields;
      const size_t left = b.n - std::min(at, b.n);
      if (elements > left / 8) {
        refuse_(named + " declares " + std::to_string(elements) + " elements; the " + std::to_string(left) +
                " bytes after its header hold at most " + std::to_string(left / 8));
      }
      for (uint64_t e = 0; e < elements; ++e) {
        const std::string element = named + " element " + std::to_string(e + 1);
        Tag m;
        tag(b, at, element, &m);
        if (m.type != kMiMatrix) refuse_(element + " is not a matrix element (type " + std::to_string(m.type) + ")");
        matrix(Bytes{b.p + m.data, m.nbytes, m.nbytes, b.swap, b.compressed}, element, depth + 1);
        at = m.next;
      }
      return;
    }
    if (cls == kSparse) {
      if (nzmax > kMaxCompressedElements) refuse_(named + " declares " + std::to_string(nzmax) + " nonzeros");
      Tag ir, jc;
      if (!tag(b, at, named + " (row indices)", &ir) || !tag(b, ir.next, named + " (column starts)", &jc)) return;
      if (ir.nbytes / 4 > uint64_t{nzmax} + 1 || jc.nbytes / 4 > extents[1] + 1) {
        refuse_(named + ": its index arrays declare " + std::to_string(ir.nbytes) + " and " +
                std::to_string(jc.nbytes) + " bytes for " + std::to_string(nzmax) + " nonzeros in " +
                std::to_string(extents[1]) + " columns");
      }
      return;
    }
    if (cls < kChar || cls > 15) return;  // function handles, opaque: no numbers read from them here
    if (count > kMaxCompressedElements && b.compressed) {
      refuse_(named + " declares " + std::to_string(count) + " elements (at most " +
              std::to_string(kMaxCompressedElements) + " read from a compressed matrix)");
    }
    Tag real;
    if (!tag(b, at, named + " (data)", &real)) return;
    const uint32_t size = type_size(real.type);
    if (size == 0 || real.nbytes != count * size) {
      refuse_(named + " declares " + std::to_string(count) + " elements; its data holds " +
              std::to_string(real.nbytes) + " bytes of type " + std::to_string(real.type));
    }
  }

 private:
  const Refusal& refuse_;
};

/// Inflates `in` up to `limit` bytes; `*whole` says whether the stream ended.
std::vector<uint8_t> inflate_prefix(const std::vector<uint8_t>& in, size_t limit, bool* whole) {
  std::vector<uint8_t> out(std::min(limit, std::max<size_t>(in.size() * 4, 4096)));
  z_stream z{};
  if (inflateInit(&z) != Z_OK) {
    *whole = false;
    out.clear();
    return out;
  }
  z.next_in = const_cast<Bytef*>(in.data());
  z.avail_in = static_cast<uInt>(in.size());
  size_t have = 0;
  int rc = Z_OK;
  while (rc == Z_OK && have < limit) {
    if (have == out.size()) out.resize(std::min(limit, out.size() * 2));
    z.next_out = out.data() + have;
    z.avail_out = static_cast<uInt>(out.size() - have);
    rc = inflate(&z, Z_NO_FLUSH);
    have = out.size() - z.avail_out;
    if (rc == Z_BUF_ERROR && z.avail_in == 0) break;  // the stream ends early
  }
  *whole = rc == Z_STREAM_END;
  inflateEnd(&z);
  out.resize(have);
  return out;
}

void check_level5(std::ifstream& in, uint64_t size, bool swap, const Refusal& refuse) {
  const Walker walk(refuse);
  uint64_t at = 128;
  for (int index = 1; at + 8 <= size; ++index) {
    const std::string where = "data element " + std::to_string(index) + " (at byte " + std::to_string(at) + ")";
    uint8_t head[8];
    in.seekg(static_cast<std::streamoff>(at));
    if (!in.read(reinterpret_cast<char*>(head), 8)) break;
    const Bytes h{head, 8, 8, swap};
    const uint32_t type = walk.u32(h, 0), nbytes = walk.u32(h, 4);
    if (nbytes > size - at - 8) {
      refuse(where + " declares " + std::to_string(nbytes) + " bytes; the file has " + std::to_string(size - at - 8) +
             " after its tag");
    }
    if (type == kMiMatrix || type == kMiCompressed) {
      // An uncompressed matrix is read whole only when it is a cell or a
      // struct (its elements are walked); otherwise its headers suffice.
      std::vector<uint8_t> raw(type == kMiCompressed ? nbytes : std::min<uint64_t>(nbytes, kHeaderPrefix));
      if (!in.read(reinterpret_cast<char*>(raw.data()), static_cast<std::streamsize>(raw.size()))) break;
      Bytes content{raw.data(), raw.size(), nbytes, swap};
      std::vector<uint8_t> inflated;
      if (type == kMiCompressed) {
        bool whole = false;
        inflated = inflate_prefix(raw, kHeaderPrefix, &whole);
        const Bytes ib{inflated.data(), inflated.size(), inflated.size(), swap};
        if (inflated.size() < 8 || walk.u32(ib, 0) != kMiMatrix) {
          refuse(where + ": a compressed element that does not inflate to a matrix element");
        }
        const uint32_t inner = walk.u32(ib, 4);
        const uint32_t cls = inflated.size() >= 20 ? walk.u32(ib, 16) & 0xff : 0;
        if (!whole && is_container(cls)) {
          inflated = inflate_prefix(raw, kMaxInflatedBytes + 8, &whole);
          if (!whole) {
            refuse(where + ": a compressed cell, struct or object larger than " +
                   std::to_string(kMaxInflatedBytes >> 20) + " MiB inflated");
          }
        }
        if (whole && uint64_t{inner} + 8 > inflated.size()) {
          refuse(where + ": its matrix declares " + std::to_string(inner) + " bytes; it inflates to " +
                 std::to_string(inflated.size() - 8));
        }
        content = Bytes{inflated.data() + 8, std::min<size_t>(inflated.size() - 8, inner), inner, swap, true};
      } else if (!content.complete()) {
        const uint32_t cls = raw.size() >= 12 ? walk.u32(content, 8) & 0xff : 0;
        if (is_container(cls)) {
          if (nbytes > kMaxInflatedBytes) refuse(where + ": a cell, struct or object larger than 64 MiB");
          raw.resize(nbytes);
          in.seekg(static_cast<std::streamoff>(at + 8));
          if (!in.read(reinterpret_cast<char*>(raw.data()), nbytes)) break;
          content = Bytes{raw.data(), raw.size(), nbytes, swap};
        }
      }
      walk.matrix(content, where, 0);
    }
    at += 8 + (type == kMiCompressed ? nbytes : pad8(nbytes));
  }
}

void check_level4(std::ifstream& in, uint64_t size, const Refusal& refuse) {
  uint64_t at = 0;
  for (int index = 1; at + 20 <= size; ++index) {
    uint32_t h[5];
    in.seekg(static_cast<std::streamoff>(at));
    if (!in.read(reinterpret_cast<char*>(h), sizeof h)) return;
    if (h[0] > 9999) for (uint32_t& v : h) v = __builtin_bswap32(v);  // the other byte order
    const uint32_t type = h[0], rows = h[1], cols = h[2], imag = h[3], namelen = h[4];
    static constexpr uint32_t kPrecisionBytes[] = {8, 4, 4, 2, 2, 1};
    // MOPT: machine 0-4, O always 0, precision 0-5, type 0-2; anything else
    // is no level-4 file, and matio's to refuse.
    const uint32_t machine = type / 1000, zero = (type / 100) % 10, precision = (type / 10) % 10, kind = type % 10;
    if (machine > 4 || zero != 0 || precision > 5 || kind > 2) return;
    const std::string where = "matrix " + std::to_string(index) + " (at byte " + std::to_string(at) + ")";
    if (namelen == 0 || namelen > kMaxNameBytes) {
      refuse(where + " declares a name of " + std::to_string(namelen) + " bytes (1 to " +
             std::to_string(kMaxNameBytes) + ")");
    }
    const uint64_t data = uint64_t{rows} * cols * kPrecisionBytes[precision] * (imag != 0 ? 2 : 1);
    const uint64_t left = size - at - 20;
    if (namelen > left || data > left - namelen) {
      refuse(where + " declares " + std::to_string(rows) + " x " + std::to_string(cols) + " elements (" +
             std::to_string(data) + " bytes) and a " + std::to_string(namelen) + "-byte name; the file has " +
             std::to_string(left) + " bytes after its header");
    }
    at += 20 + namelen + data;
  }
}

}  // namespace

void check_mat_file_sizes(const std::string& fn, const std::string& path) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return;  // matio says why
  const auto end = in.tellg();
  if (end < 0) return;
  const uint64_t size = static_cast<uint64_t>(end);
  const Refusal refuse(fn, path);
  uint8_t header[128];
  in.seekg(0);
  if (size >= 128 && in.read(reinterpret_cast<char*>(header), 128)) {
    const bool le = header[126] == 'I' && header[127] == 'M', be = header[126] == 'M' && header[127] == 'I';
    if (le || be) {
      const bool swap = be;  // this machine is little-endian (x86-64)
      const uint16_t version =
          swap ? uint16_t(header[124] << 8 | header[125]) : uint16_t(header[125] << 8 | header[124]);
      if (version == 0x0200) return;  // level 7.3: HDF5
      check_level5(in, size, swap, refuse);
      return;
    }
  }
  in.clear();
  check_level4(in, size, refuse);
}

}  // namespace ase
