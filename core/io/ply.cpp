// SPDX-License-Identifier: Apache-2.0
#include "core/io/ply.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "core/base/atomic_file.h"

namespace mvhsi::io {
namespace {

namespace fs = std::filesystem;

bool isIdentifier(std::string_view s) {
  if (s.empty()) return false;
  auto alpha = [](char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; };
  auto digit = [](char c) { return c >= '0' && c <= '9'; };
  if (!alpha(s[0])) return false;
  return std::all_of(s.begin(), s.end(), [&](char c) { return alpha(c) || digit(c); });
}

bool isReservedName(std::string_view s) {
  static constexpr std::string_view kReserved[] = {"x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"};
  return std::find(std::begin(kReserved), std::end(kReserved), s) != std::end(kReserved);
}

// ---- writing ----------------------------------------------------------------------------------------

void appendRaw(std::string& out, const void* p, size_t n) { out.append(static_cast<const char*>(p), n); }

std::string header(const PlyData& d, PlyFormat format) {
  std::string h = "ply\n";
  h += format == PlyFormat::kAscii ? "format ascii 1.0\n" : "format binary_little_endian 1.0\n";
  for (const auto& c : d.comments) h += "comment " + c + "\n";
  h += fmt::format("element vertex {}\n", d.positions.size());
  h += "property float x\nproperty float y\nproperty float z\n";
  if (!d.normals.empty()) h += "property float nx\nproperty float ny\nproperty float nz\n";
  if (!d.colors.empty()) h += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  for (const auto& p : d.properties) {
    // "uint16", not "ushort": meshio 7 (Debian 12) knows only the sized name for 16-bit binary properties.
    const char* type = p.type == PlyType::kUInt8 ? "uchar" : p.type == PlyType::kUInt16 ? "uint16" : "float";
    h += fmt::format("property {} {}\n", type, p.name);
  }
  if (!d.faces.empty()) {
    h += fmt::format("element face {}\n", d.faces.size());
    h += "property list uchar int vertex_indices\n";
  }
  h += "end_header\n";
  return h;
}

// Integer properties: rounded and clamped to the type's range, NaN as 0.
template <typename T>
T toInteger(float v) {
  return std::isfinite(v) ? cv::saturate_cast<T>(v) : T{0};
}

Status writeBody(std::ofstream& out, const PlyData& d, PlyFormat format) {
  const size_t n = d.positions.size();
  const bool has_n = !d.normals.empty(), has_c = !d.colors.empty();
  std::string buf;
  constexpr size_t kFlush = 1 << 22;
  buf.reserve(kFlush + 4096);
  auto flush = [&] {
    out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
    buf.clear();
  };
  static_assert(std::endian::native == std::endian::little, "PLY writer assumes a little-endian host");
  for (size_t i = 0; i < n; ++i) {
    if (format == PlyFormat::kAscii) {
      const auto& p = d.positions[i];
      buf += fmt::format("{} {} {}", p[0], p[1], p[2]);
      if (has_n) buf += fmt::format(" {} {} {}", d.normals[i][0], d.normals[i][1], d.normals[i][2]);
      if (has_c) buf += fmt::format(" {} {} {}", d.colors[i][2], d.colors[i][1], d.colors[i][0]);
      for (const auto& prop : d.properties) {
        if (prop.type == PlyType::kUInt8)
          buf += fmt::format(" {}", toInteger<uint8_t>(prop.values[i]));
        else if (prop.type == PlyType::kUInt16)
          buf += fmt::format(" {}", toInteger<uint16_t>(prop.values[i]));
        else
          buf += fmt::format(" {}", prop.values[i]);
      }
      buf += '\n';
    } else {
      appendRaw(buf, &d.positions[i], 12);
      if (has_n) appendRaw(buf, &d.normals[i], 12);
      if (has_c) {
        const uint8_t rgb[3] = {d.colors[i][2], d.colors[i][1], d.colors[i][0]};
        appendRaw(buf, rgb, 3);
      }
      for (const auto& prop : d.properties) {
        if (prop.type == PlyType::kUInt8) {
          const uint8_t b = toInteger<uint8_t>(prop.values[i]);
          appendRaw(buf, &b, 1);
        } else if (prop.type == PlyType::kUInt16) {
          const uint16_t b = toInteger<uint16_t>(prop.values[i]);
          appendRaw(buf, &b, 2);
        } else {
          appendRaw(buf, &prop.values[i], 4);
        }
      }
    }
    if (buf.size() >= kFlush) flush();
  }
  for (const auto& f : d.faces) {
    if (format == PlyFormat::kAscii) {
      buf += fmt::format("3 {} {} {}\n", f[0], f[1], f[2]);
    } else {
      const uint8_t three = 3;
      appendRaw(buf, &three, 1);
      const int32_t idx[3] = {f[0], f[1], f[2]};
      appendRaw(buf, idx, 12);
    }
    if (buf.size() >= kFlush) flush();
  }
  flush();
  return out.good() ? OkStatus() : absl::ResourceExhaustedError("write failed (disk full?)");
}

// ---- reading ----------------------------------------------------------------------------------------

enum class Type { kInt8, kUInt8, kInt16, kUInt16, kInt32, kUInt32, kFloat32, kFloat64 };

StatusOr<Type> parseType(std::string_view s) {
  if (s == "char" || s == "int8") return Type::kInt8;
  if (s == "uchar" || s == "uint8") return Type::kUInt8;
  if (s == "short" || s == "int16") return Type::kInt16;
  if (s == "ushort" || s == "uint16") return Type::kUInt16;
  if (s == "int" || s == "int32") return Type::kInt32;
  if (s == "uint" || s == "uint32") return Type::kUInt32;
  if (s == "float" || s == "float32") return Type::kFloat32;
  if (s == "double" || s == "float64") return Type::kFloat64;
  return absl::InvalidArgumentError(fmt::format("unknown property type '{}'", s));
}

size_t typeSize(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUInt8:
      return 1;
    case Type::kInt16:
    case Type::kUInt16:
      return 2;
    case Type::kInt32:
    case Type::kUInt32:
    case Type::kFloat32:
      return 4;
    case Type::kFloat64:
      return 8;
  }
  return 0;
}

struct PropertyDef {
  std::string name;
  Type type = Type::kFloat32;
  bool is_list = false;
  Type count_type = Type::kUInt8;
};

struct ElementDef {
  std::string name;
  size_t count = 0;
  std::vector<PropertyDef> props;
};

enum class Encoding { kAscii, kLittle, kBig };

template <typename T>
double as(const unsigned char* bytes) {
  T v;
  std::memcpy(&v, bytes, sizeof v);
  return static_cast<double>(v);
}

// One value of type `t` from its bytes in host order.
double decode(Type t, const unsigned char* b) {
  switch (t) {
    case Type::kInt8:
      return as<int8_t>(b);
    case Type::kUInt8:
      return as<uint8_t>(b);
    case Type::kInt16:
      return as<int16_t>(b);
    case Type::kUInt16:
      return as<uint16_t>(b);
    case Type::kInt32:
      return as<int32_t>(b);
    case Type::kUInt32:
      return as<uint32_t>(b);
    case Type::kFloat32:
      return as<float>(b);
    case Type::kFloat64:
      return as<double>(b);
  }
  return 0.0;
}

// Cursor over the body: binary (either byte order) or whitespace-separated ASCII tokens.
class Reader {
 public:
  Reader(std::string_view body, Encoding enc) : body_(body), enc_(enc) {}

  bool read(Type t, double* out) {
    if (enc_ == Encoding::kAscii) return readAscii(out);
    const size_t n = typeSize(t);
    if (pos_ + n > body_.size()) return false;
    unsigned char b[8];
    std::memcpy(b, body_.data() + pos_, n);
    pos_ += n;
    if ((enc_ == Encoding::kBig) != (std::endian::native == std::endian::big)) std::reverse(b, b + n);
    *out = decode(t, b);
    return true;
  }

  // Bytes not yet read: bounds how many items a count in the file can honestly promise.
  size_t remaining() const { return body_.size() - pos_; }
  bool ascii() const { return enc_ == Encoding::kAscii; }

 private:
  bool readAscii(double* out) {
    while (pos_ < body_.size() && std::isspace(static_cast<unsigned char>(body_[pos_]))) ++pos_;
    if (pos_ >= body_.size()) return false;
    size_t end = pos_;
    while (end < body_.size() && !std::isspace(static_cast<unsigned char>(body_[end]))) ++end;
    const std::string token(body_.substr(pos_, end - pos_));
    pos_ = end;
    if (token == "nan" || token == "-nan" || token == "NaN") {
      *out = std::numeric_limits<double>::quiet_NaN();
      return true;
    }
    char* stop = nullptr;
    *out = std::strtod(token.c_str(), &stop);
    return stop != nullptr && *stop == '\0';
  }

  std::string_view body_;
  Encoding enc_;
  size_t pos_ = 0;
};

}  // namespace

const PlyProperty* PlyData::property(std::string_view name) const {
  for (const auto& p : properties)
    if (p.name == name) return &p;
  return nullptr;
}

PlyProperty* PlyData::property(std::string_view name) {
  for (auto& p : properties)
    if (p.name == name) return &p;
  return nullptr;
}

Status PlyData::setProperty(std::string name, std::vector<float> values, PlyType type) {
  if (!isIdentifier(name) || isReservedName(name))
    return absl::InvalidArgumentError(fmt::format("PLY property name '{}' is not a usable identifier", name));
  if (values.size() != positions.size())
    return absl::InvalidArgumentError(fmt::format("PLY property '{}' has {} values for {} vertices", name,
                                                  values.size(), positions.size()));
  if (auto* p = property(name)) {
    p->values = std::move(values);
    p->type = type;
  } else {
    properties.push_back({std::move(name), std::move(values), type});
  }
  return OkStatus();
}

Status validatePly(const PlyData& d) {
  const size_t n = d.positions.size();
  if (!d.normals.empty() && d.normals.size() != n)
    return absl::InvalidArgumentError(fmt::format("PLY: {} normals for {} vertices", d.normals.size(), n));
  if (!d.colors.empty() && d.colors.size() != n)
    return absl::InvalidArgumentError(fmt::format("PLY: {} colours for {} vertices", d.colors.size(), n));
  for (size_t i = 0; i < d.properties.size(); ++i) {
    const auto& p = d.properties[i];
    if (!isIdentifier(p.name) || isReservedName(p.name))
      return absl::InvalidArgumentError(fmt::format("PLY: property name '{}' is not usable", p.name));
    if (p.values.size() != n)
      return absl::InvalidArgumentError(
          fmt::format("PLY: property '{}' has {} values for {} vertices", p.name, p.values.size(), n));
    for (size_t j = 0; j < i; ++j)
      if (d.properties[j].name == p.name)
        return absl::InvalidArgumentError(fmt::format("PLY: property '{}' appears twice", p.name));
  }
  for (const auto& c : d.comments)
    if (c.find('\n') != std::string::npos || c.find('\r') != std::string::npos)
      return absl::InvalidArgumentError("PLY: a comment contains a line break");
  if (n > static_cast<size_t>(std::numeric_limits<int32_t>::max()))
    return absl::InvalidArgumentError("PLY: too many vertices for int32 face indices");
  for (size_t i = 0; i < d.faces.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (d.faces[i][k] < 0 || static_cast<size_t>(d.faces[i][k]) >= n)
        return absl::InvalidArgumentError(
            fmt::format("PLY: face {} refers to vertex {} of {}", i, d.faces[i][k], n));
  return OkStatus();
}

Status writePly(const fs::path& path, const PlyData& data, PlyFormat format) {
  if (Status s = validatePly(data); !s.ok()) return annotate(s, path.string());
  const std::string head = header(data, format);
  Status s = writeFileAtomicWith(path, [&](const fs::path& tmp) -> Status {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return absl::PermissionDeniedError(fmt::format("cannot open {} for writing", tmp.string()));
    out.write(head.data(), static_cast<std::streamsize>(head.size()));
    MVHSI_RETURN_IF_ERROR(writeBody(out, data, format));
    out.close();
    return out.good() ? OkStatus() : absl::ResourceExhaustedError("closing the file failed (disk full?)");
  });
  return annotate(s, path.string());
}

namespace {

Status notPly(std::string_view where, std::string_view why) {
  return absl::InvalidArgumentError(fmt::format("{}: not a valid PLY file: {}", where, why));
}

Status truncatedBody(std::string_view where, std::string_view element, size_t item) {
  return absl::DataLossError(
      fmt::format("{}: PLY body ends early or is corrupt (element '{}', item {})", where, element, item));
}

struct Header {
  Encoding encoding = Encoding::kAscii;
  std::vector<ElementDef> elements;
  std::vector<std::string> comments;
  size_t body_start = 0;  // offset of the first byte after "end_header\n"
};

// One `property …` line of the header.
StatusOr<PropertyDef> parseProperty(std::istringstream& ls, const std::string& line, std::string_view where) {
  PropertyDef p;
  std::string t;
  ls >> t;
  if (t == "list") {
    std::string ct, it;
    ls >> ct >> it >> p.name;
    auto ctype = parseType(ct);
    auto itype = parseType(it);
    if (!ctype.ok() || !itype.ok() || p.name.empty())
      return notPly(where, fmt::format("malformed line '{}'", line));
    p.is_list = true;
    p.count_type = *ctype;
    p.type = *itype;
  } else {
    auto type = parseType(t);
    ls >> p.name;
    if (!type.ok() || p.name.empty()) return notPly(where, fmt::format("malformed line '{}'", line));
    p.type = *type;
  }
  return p;
}

StatusOr<Header> parseHeader(const std::string& file, std::string_view where) {
  if (file.rfind("ply", 0) != 0) return notPly(where, "it does not start with 'ply'");
  const size_t end_header = file.find("end_header");
  if (end_header == std::string::npos) return notPly(where, "no 'end_header' line");
  Header h;
  h.body_start = file.find('\n', end_header);
  if (h.body_start == std::string::npos) return notPly(where, "nothing after 'end_header'");
  ++h.body_start;
  std::istringstream hs(file.substr(0, end_header));
  std::string line;
  std::getline(hs, line);  // "ply"
  bool have_format = false;
  while (std::getline(hs, line)) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ls(line);
    std::string key;
    ls >> key;
    if (key.empty()) continue;
    if (key == "format") {
      std::string f, v;
      ls >> f >> v;
      if (f == "ascii")
        h.encoding = Encoding::kAscii;
      else if (f == "binary_little_endian")
        h.encoding = Encoding::kLittle;
      else if (f == "binary_big_endian")
        h.encoding = Encoding::kBig;
      else
        return notPly(where, fmt::format("unknown format '{}'", f));
      have_format = true;
    } else if (key == "comment" || key == "obj_info") {
      if (key == "comment") h.comments.push_back(line.size() > 8 ? line.substr(8) : "");
    } else if (key == "element") {
      ElementDef e;
      long long count = -1;
      ls >> e.name >> count;
      if (e.name.empty() || count < 0) return notPly(where, fmt::format("malformed line '{}'", line));
      e.count = static_cast<size_t>(count);
      h.elements.push_back(std::move(e));
    } else if (key == "property") {
      if (h.elements.empty()) return notPly(where, "a property before any element");
      MVHSI_ASSIGN_OR_RETURN(PropertyDef p, parseProperty(ls, line, where));
      h.elements.back().props.push_back(std::move(p));
    } else {
      return notPly(where, fmt::format("unexpected header line '{}'", line));
    }
  }
  if (!have_format) return notPly(where, "no 'format' line");
  return h;
}

// The smallest number of body bytes one item of `e` can take (every list empty; an ASCII value is at least
// one character and a separator), so that a count in the header is checked against the file's size before
// anything is allocated for it: "element vertex 1000000000000" in a 200-byte file is corrupt, not a reason to
// reserve terabytes.
size_t minItemBytes(const ElementDef& e, bool ascii) {
  size_t n = 0;
  for (const auto& p : e.props) n += ascii ? 2 : typeSize(p.is_list ? p.count_type : p.type);
  return n;
}

Status checkElementCount(const Reader& reader, const ElementDef& e, std::string_view where) {
  if (e.count == 0) return OkStatus();
  const size_t per_item = minItemBytes(e, reader.ascii());
  if (per_item == 0)
    return notPly(where, fmt::format("element '{}' has {} items but no properties", e.name, e.count));
  const size_t room = (reader.remaining() + (reader.ascii() ? 1 : 0)) / per_item;
  if (e.count > room)
    return absl::DataLossError(
        fmt::format("{}: element '{}' declares {} items but the rest of the file holds at "
                    "most {}",
                    where, e.name, e.count, room));
  return OkStatus();
}

// Reads a list's length: false unless it is a whole number that the rest of the body can hold (each entry
// takes at least one byte), so a corrupt count neither allocates nor loops beyond the file.
bool readListCount(Reader& reader, const PropertyDef& p, size_t* count) {
  double cnt = 0;
  if (!reader.read(p.count_type, &cnt)) return false;
  if (!(cnt >= 0) || cnt != std::floor(cnt) || cnt > static_cast<double>(reader.remaining())) return false;
  *count = static_cast<size_t>(cnt);
  return true;
}

// Reads one property's value (or list) of the current item and drops it: false when the body ends early.
bool skipProperty(Reader& reader, const PropertyDef& p) {
  double v = 0;
  if (!p.is_list) return reader.read(p.type, &v);
  size_t cnt = 0;
  if (!readListCount(reader, p, &cnt)) return false;
  for (size_t j = 0; j < cnt; ++j)
    if (!reader.read(p.type, &v)) return false;
  return true;
}

// Where each vertex property goes: 0..2 xyz, 3..5 normal, 6..8 rgb, 100+k custom property k, −1 dropped.
struct VertexSlots {
  std::vector<int> slot;
  std::vector<std::string> custom;
  int xyz = 0, normal = 0, colour = 0;
};

VertexSlots vertexSlots(const ElementDef& e) {
  VertexSlots v;
  v.slot.assign(e.props.size(), -1);
  for (size_t k = 0; k < e.props.size(); ++k) {
    const auto& p = e.props[k];
    if (p.is_list) continue;
    static constexpr std::string_view kStd[] = {"x", "y", "z", "nx", "ny", "nz", "red", "green", "blue"};
    auto it = std::find(std::begin(kStd), std::end(kStd), p.name);
    if (it != std::end(kStd)) {
      const int s = static_cast<int>(it - std::begin(kStd));
      v.slot[k] = s;
      (s < 3 ? v.xyz : s < 6 ? v.normal : v.colour)++;
    } else if (p.name != "alpha") {
      v.slot[k] = 100 + static_cast<int>(v.custom.size());
      v.custom.push_back(p.name);
    }
  }
  return v;
}

Status readVertices(Reader& reader, const ElementDef& e, std::string_view where, PlyData& data) {
  const VertexSlots v = vertexSlots(e);
  if (v.xyz != 3) return notPly(where, "the vertex element lacks x, y or z");
  data.positions.assign(e.count, cv::Vec3f(0, 0, 0));
  if (v.normal == 3) data.normals.assign(e.count, cv::Vec3f(0, 0, 0));
  if (v.colour == 3) data.colors.assign(e.count, cv::Vec3b(0, 0, 0));
  for (size_t k = 0; k < e.props.size(); ++k) {
    if (v.slot[k] < 100) continue;
    const Type t = e.props[k].type;
    const PlyType type = t == Type::kUInt8    ? PlyType::kUInt8
                         : t == Type::kUInt16 ? PlyType::kUInt16
                                              : PlyType::kFloat32;
    data.properties.push_back({e.props[k].name, std::vector<float>(e.count, 0.f), type});
  }
  for (size_t i = 0; i < e.count; ++i) {
    for (size_t k = 0; k < e.props.size(); ++k) {
      const auto& p = e.props[k];
      if (p.is_list) {
        if (!skipProperty(reader, p)) return truncatedBody(where, e.name, i);
        continue;
      }
      double value = 0;
      if (!reader.read(p.type, &value)) return truncatedBody(where, e.name, i);
      const int s = v.slot[k];
      if (s < 0) continue;
      if (s < 3) {
        data.positions[i][s] = static_cast<float>(value);
      } else if (s < 6) {
        if (v.normal == 3) data.normals[i][s - 3] = static_cast<float>(value);
      } else if (s < 9) {
        if (v.colour == 3) {
          const bool is_float = p.type == Type::kFloat32 || p.type == Type::kFloat64;
          const double c = is_float ? value * 255.0 : value;
          data.colors[i][2 - (s - 6)] = cv::saturate_cast<uint8_t>(c);  // file RGB → memory BGR
        }
      } else {
        data.properties[static_cast<size_t>(s - 100)].values[i] = static_cast<float>(value);
      }
    }
  }
  return OkStatus();
}

// Faces of the vertex_indices (or vertex_index) list, polygons fanned into triangles.
Status readFaces(Reader& reader, const ElementDef& e, std::string_view where, PlyData& data) {
  int list_k = -1;
  for (size_t k = 0; k < e.props.size(); ++k)
    if (e.props[k].is_list && (e.props[k].name == "vertex_indices" || e.props[k].name == "vertex_index"))
      list_k = static_cast<int>(k);
  data.faces.reserve(e.count);
  for (size_t i = 0; i < e.count; ++i) {
    for (size_t k = 0; k < e.props.size(); ++k) {
      const auto& p = e.props[k];
      double v = 0;
      if (!p.is_list) {
        if (!reader.read(p.type, &v)) return truncatedBody(where, e.name, i);
        continue;
      }
      size_t cnt = 0;
      if (!readListCount(reader, p, &cnt)) return truncatedBody(where, e.name, i);
      std::vector<int> idx(cnt);
      for (auto& x : idx) {
        if (!reader.read(p.type, &v)) return truncatedBody(where, e.name, i);
        // Range-checked before the conversion (out of int range it is undefined); the vertex count check
        // below names the face.
        if (!(v >= std::numeric_limits<int>::min() && v <= std::numeric_limits<int>::max()))
          return absl::DataLossError(
              fmt::format("{}: face {} has vertex index {}, which is not a vertex number", where, i, v));
        x = static_cast<int>(v);
      }
      if (static_cast<int>(k) != list_k) continue;
      for (size_t j = 2; j < idx.size(); ++j) data.faces.emplace_back(idx[0], idx[j - 1], idx[j]);
    }
  }
  return OkStatus();
}

}  // namespace

StatusOr<PlyData> readPly(const fs::path& path) {
  const std::string where = path.string();
  MVHSI_ASSIGN_OR_RETURN(std::string file, readFile(path));
  MVHSI_ASSIGN_OR_RETURN(Header h, parseHeader(file, where));
  PlyData data;
  data.comments = std::move(h.comments);
  Reader reader(std::string_view(file).substr(h.body_start), h.encoding);
  bool saw_vertex = false;
  for (const auto& e : h.elements) {
    MVHSI_RETURN_IF_ERROR(checkElementCount(reader, e, where));
    if (e.name == "vertex") {
      // A second vertex element would index the first one's property arrays (a heap overflow found by
      // fuzzing: tests/fuzz/corpus/ply/regress-*); no writer produces one.
      if (saw_vertex) return notPly(where, "more than one vertex element");
      saw_vertex = true;
      MVHSI_RETURN_IF_ERROR(readVertices(reader, e, where, data));
    } else if (e.name == "face") {
      MVHSI_RETURN_IF_ERROR(readFaces(reader, e, where, data));
    } else {
      for (size_t i = 0; i < e.count; ++i)
        for (const auto& p : e.props)
          if (!skipProperty(reader, p)) return truncatedBody(where, e.name, i);
    }
  }
  if (!saw_vertex) return notPly(where, "no vertex element");
  for (size_t i = 0; i < data.faces.size(); ++i)
    for (int k = 0; k < 3; ++k)
      if (data.faces[i][k] < 0 || static_cast<size_t>(data.faces[i][k]) >= data.positions.size())
        return absl::DataLossError(fmt::format("{}: face {} refers to vertex {} but the file has {} vertices",
                                               where, i, data.faces[i][k], data.positions.size()));
  return data;
}

}  // namespace mvhsi::io
