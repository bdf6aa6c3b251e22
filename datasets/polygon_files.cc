#include "datasets/polygon_files.h"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <optional>
#include <string_view>

#include "core/error.h"

namespace stablegrasp::datasets {
namespace {

using core::InputError;

bool IsSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\n' || c == '\v' || c == '\f';
}

/// The next whitespace-separated token of `rest` (empty at its end); `rest` moves past it.
std::string_view NextToken(std::string_view& rest) {
  size_t a = 0;
  while (a < rest.size() && IsSpace(rest[a])) ++a;
  size_t b = a;
  while (b < rest.size() && !IsSpace(rest[b])) ++b;
  const std::string_view token = rest.substr(a, b - a);
  rest.remove_prefix(b);
  return token;
}

template <typename T>
bool ParseWhole(std::string_view t, T& value) {
  if (t.size() > 1 && t[0] == '+') t.remove_prefix(1);
  const auto [end, ec] = std::from_chars(t.data(), t.data() + t.size(), value);
  return !t.empty() && ec == std::errc() && end == t.data() + t.size();
}

/// At most 60 printable characters of `s`, for a message.
std::string Shown(std::string_view s) {
  std::string out(s.substr(0, 60));
  for (char& c : out)
    if (!std::isprint(static_cast<unsigned char>(c))) c = '?';
  return out;
}

std::string Lower3(const std::string& s) {
  std::string t = s.substr(0, 3);
  for (char& c : t) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return t;
}

// --- PLY ------------------------------------------------------------------------------------

enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

std::optional<Type> TypeNamed(const std::string& name) {
  static const std::pair<const char*, Type> kNames[] = {
      {"char", Type::kInt8},      {"int8", Type::kInt8},       {"uchar", Type::kUint8},
      {"uint8", Type::kUint8},    {"short", Type::kInt16},     {"int16", Type::kInt16},
      {"ushort", Type::kUint16},  {"uint16", Type::kUint16},   {"int", Type::kInt32},
      {"int32", Type::kInt32},    {"uint", Type::kUint32},     {"uint32", Type::kUint32},
      {"float", Type::kFloat32},  {"float32", Type::kFloat32}, {"double", Type::kFloat64},
      {"float64", Type::kFloat64}};
  for (const auto& [n, t] : kNames)
    if (name == n) return t;
  return std::nullopt;
}

size_t SizeOf(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUint8:
      return 1;
    case Type::kInt16:
    case Type::kUint16:
      return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32:
      return 4;
    case Type::kFloat64:
      return 8;
  }
  return 1;
}

bool IsIntegral(Type t) { return t != Type::kFloat32 && t != Type::kFloat64; }

struct Property {
  std::string name;
  Type type{Type::kFloat32};  ///< Of the value, or of a list's items.
  bool list{false};
  Type count_type{Type::kUint8};
};

struct Element {
  std::string name;
  uint64_t count{0};
  std::vector<Property> properties;
};

enum class Format { kAscii, kLittleEndian, kBigEndian };

struct PlyHeader {
  Format format{Format::kAscii};
  std::vector<Element> elements;
  size_t data_begin{0};  ///< Offset of the first byte after the end_header line.
};

PlyHeader ParsePlyHeader(const std::string& path, const std::string& bytes) {
  PlyHeader h;
  bool have_format = false;
  const std::string where = "PLY file '" + path + "'";
  size_t at = 0;
  for (int number = 1;; ++number) {
    const size_t eol = bytes.find('\n', at);
    if (eol == std::string::npos)
      throw InputError(where + " has no end_header line (its header runs to the end of the file)");
    std::string_view line(bytes.data() + at, eol - at);
    at = eol + 1;
    std::vector<std::string> w;
    for (std::string_view rest = line;;) {
      const std::string_view t = NextToken(rest);
      if (t.empty()) break;
      w.emplace_back(t);
    }
    auto malformed = [&] {
      return InputError(where + " has a malformed header line " + std::to_string(number) + ": '" +
                        Shown(line) + "'");
    };
    if (number == 1) {
      if (w.size() != 1 || w[0] != "ply")
        throw InputError(where + " does not begin with the line \"ply\"");
      continue;
    }
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      if (w.size() != 1) throw malformed();
      break;
    }
    if (w[0] == "format") {
      if (w.size() != 3 || w[2] != "1.0" || have_format || !h.elements.empty()) throw malformed();
      if (w[1] == "ascii")
        h.format = Format::kAscii;
      else if (w[1] == "binary_little_endian")
        h.format = Format::kLittleEndian;
      else if (w[1] == "binary_big_endian")
        h.format = Format::kBigEndian;
      else
        throw malformed();
      have_format = true;
    } else if (w[0] == "element") {
      Element e;
      if (w.size() != 3 || !ParseWhole(w[2], e.count) || w[2][0] == '+') throw malformed();
      e.name = w[1];
      for (const Element& other : h.elements)
        if (other.name == e.name)
          throw InputError(where + " declares the element '" + Shown(e.name) + "' twice");
      h.elements.push_back(std::move(e));
    } else if (w[0] == "property") {
      if (h.elements.empty()) throw malformed();  // a property of no element
      Property p;
      if (w.size() == 3 && TypeNamed(w[1])) {
        p.type = *TypeNamed(w[1]);
        p.name = w[2];
      } else if (w.size() == 5 && w[1] == "list" && TypeNamed(w[2]) && TypeNamed(w[3]) &&
                 IsIntegral(*TypeNamed(w[2]))) {
        p.list = true;
        p.count_type = *TypeNamed(w[2]);
        p.type = *TypeNamed(w[3]);
        p.name = w[4];
      } else {
        throw malformed();
      }
      h.elements.back().properties.push_back(std::move(p));
    } else {
      throw malformed();
    }
  }
  if (!have_format) throw InputError(where + " has no format line");
  h.data_begin = at;
  return h;
}

/// Reads a PLY's values one at a time, ascii or binary, never past the end of the data.
class PlyValues {
 public:
  PlyValues(const std::string& bytes, size_t begin, Format format)
      : p_(bytes.data() + begin), end_(bytes.data() + bytes.size()), format_(format) {}

  /// The next value, of type `t`; nothing at the end of the data or for a token that is no
  /// number (ascii).
  std::optional<double> Next(Type t) {
    if (format_ == Format::kAscii) {
      std::string_view rest(p_, static_cast<size_t>(end_ - p_));
      const std::string_view token = NextToken(rest);
      p_ = rest.data();
      double v = 0;
      if (!ParseWhole(token, v) || (IsIntegral(t) && v != std::floor(v))) return std::nullopt;
      return v;
    }
    const size_t n = SizeOf(t);
    if (static_cast<size_t>(end_ - p_) < n) return std::nullopt;
    unsigned char b[8];
    std::memcpy(b, p_, n);
    p_ += n;
    if ((format_ == Format::kBigEndian) != (std::endian::native == std::endian::big))
      std::reverse(b, b + n);
    switch (t) {
      case Type::kInt8:
        return static_cast<double>(static_cast<int8_t>(b[0]));
      case Type::kUint8:
        return static_cast<double>(b[0]);
      case Type::kInt16:
        return Get<int16_t>(b);
      case Type::kUint16:
        return Get<uint16_t>(b);
      case Type::kInt32:
        return Get<int32_t>(b);
      case Type::kUint32:
        return Get<uint32_t>(b);
      case Type::kFloat32:
        return Get<float>(b);
      case Type::kFloat64:
        return Get<double>(b);
    }
    return std::nullopt;
  }

 private:
  template <typename T>
  static double Get(const unsigned char* b) {
    T v;
    std::memcpy(&v, b, sizeof(T));
    return static_cast<double>(v);
  }
  const char* p_;
  const char* end_;
  Format format_;
};

int IndexOf(const Element& e, std::initializer_list<const char*> names, bool list) {
  for (size_t i = 0; i < e.properties.size(); ++i)
    for (const char* n : names)
      if (e.properties[i].name == n && e.properties[i].list == list) return static_cast<int>(i);
  return -1;
}

// --- OFF ------------------------------------------------------------------------------------

/// The lines of an OFF file with their comments ('#' to the end of the line) removed, skipping
/// the lines left blank.
class OffLines {
 public:
  explicit OffLines(const std::string& bytes) : rest_(bytes) {}
  /// The next line with a token on it; nothing at the end of the file.
  std::optional<std::string_view> Next() {
    while (!rest_.empty()) {
      const size_t eol = std::min(rest_.find('\n'), rest_.size());
      std::string_view line = rest_.substr(0, eol);
      rest_.remove_prefix(std::min(eol + 1, rest_.size()));
      line = line.substr(0, std::min(line.find('#'), line.size()));
      std::string_view probe = line;
      if (!NextToken(probe).empty()) return line;
    }
    return std::nullopt;
  }

 private:
  std::string_view rest_;
};

}  // namespace

bool LooksLikePly(const std::string& head, const std::string& extension) {
  return Lower3(head) == "ply" || extension == ".ply";
}

bool LooksLikeOff(const std::string& head, const std::string& extension) {
  return Lower3(head) == "off" || extension == ".off";
}

PolygonSoup ReadPly(const std::string& path, const std::string& bytes) {
  const PlyHeader h = ParsePlyHeader(path, bytes);
  const std::string where = "PLY file '" + path + "'";
  PolygonSoup soup;
  PlyValues values(bytes, h.data_begin, h.format);
  const size_t data_bytes = bytes.size() - h.data_begin;
  bool have_vertices = false;
  for (const Element& e : h.elements) {
    if (e.count == 0) continue;
    if (e.properties.empty())
      throw InputError(where + " declares " + std::to_string(e.count) + " of the element '" +
                       Shown(e.name) + "' without properties");
    const bool is_vertex = e.name == "vertex", is_face = e.name == "face";
    int xyz[3] = {-1, -1, -1}, polygon = -1;
    if (is_vertex) {
      xyz[0] = IndexOf(e, {"x"}, false);
      xyz[1] = IndexOf(e, {"y"}, false);
      xyz[2] = IndexOf(e, {"z"}, false);
      if (*std::min_element(xyz, xyz + 3) < 0)
        throw InputError(where + " has vertices without the properties x, y and z");
      have_vertices = true;
    }
    if (is_face) {
      polygon = IndexOf(e, {"vertex_indices", "vertex_index"}, true);
      if (polygon >= 0 && !IsIntegral(e.properties[static_cast<size_t>(polygon)].type))
        throw InputError(where + " has faces whose vertex indices are not integers");
    }
    // Each instance takes a byte at least (two in ascii): what is reserved never exceeds the data.
    const uint64_t fits = data_bytes / (h.format == Format::kAscii ? 2 : 1) + 1;
    if (is_vertex) soup.positions.reserve(static_cast<size_t>(std::min(e.count, fits)));
    if (is_face && polygon >= 0)
      soup.polygon_ends.reserve(static_cast<size_t>(std::min(e.count, fits)));
    for (uint64_t i = 0; i < e.count; ++i) {
      auto fail = [&](const std::string& what) {
        return InputError(where + " " + what + " in element '" + Shown(e.name) + "' " +
                          std::to_string(i) + " of " + std::to_string(e.count));
      };
      std::array<float, 3> position{};
      for (size_t k = 0; k < e.properties.size(); ++k) {
        const Property& p = e.properties[k];
        if (!p.list) {
          const auto v = values.Next(p.type);
          if (!v)
            throw fail("ends or holds a value that is no " +
                       std::string(IsIntegral(p.type) ? "integer" : "number"));
          for (int c = 0; c < 3; ++c)
            if (static_cast<int>(k) == xyz[c])
              position[static_cast<size_t>(c)] = static_cast<float>(*v);
          continue;
        }
        const auto count = values.Next(p.count_type);
        if (!count || *count < 0) throw fail("ends or holds a list length that is no count");
        const bool keep = static_cast<int>(k) == polygon;
        for (double j = 0; j < *count; ++j) {  // items are read, never reserved for
          const auto v = values.Next(p.type);
          if (!v) throw fail("ends inside a list");
          if (keep) {
            if (*v < 0 || *v > std::numeric_limits<uint32_t>::max()) {
              char index[32];  // %g: an index past int64's range cannot be cast to it
              std::snprintf(index, sizeof index, "%.17g", *v);
              throw fail(std::string("has the vertex index ") + index);
            }
            soup.corners.push_back(static_cast<uint32_t>(*v));
          }
        }
        if (keep) soup.polygon_ends.push_back(soup.corners.size());
      }
      if (is_vertex) soup.positions.push_back(position);
    }
  }
  if (!have_vertices) throw InputError(where + " holds no vertices");
  return soup;
}

PolygonSoup ReadOff(const std::string& path, const std::string& bytes) {
  const std::string where = "OFF file '" + path + "'";
  OffLines lines(bytes);
  std::optional<std::string_view> line = lines.Next();
  if (!line) throw InputError(where + " holds nothing but comments");
  std::string_view rest = *line;
  std::string_view token = NextToken(rest);
  bool homogeneous = false;
  if (token.size() >= 3 && token.substr(token.size() - 3) == "OFF") {
    std::string_view prefix = token.substr(0, token.size() - 3);
    auto take = [&](std::string_view p) {
      const bool has = prefix.substr(0, p.size()) == p;
      if (has) prefix.remove_prefix(p.size());
      return has;
    };
    take("ST");
    take("C");
    take("N");
    homogeneous = take("4");
    const bool dimension = take("n");
    if (!prefix.empty())
      throw InputError(where + " begins with the unknown keyword '" + Shown(token) + "'");
    if (dimension) {
      const std::string_view d = NextToken(rest);
      if (d != "3")
        throw InputError(where + " has vertices of dimension '" + Shown(d) +
                         "': only 3 is supported");
    }
    token = NextToken(rest);
    if (token == "BINARY") throw InputError(where + " is a binary OFF, which is not supported");
    if (token.empty()) {  // the counts are on the next line
      line = lines.Next();
      if (!line) throw InputError(where + " has no vertex and face counts");
      rest = *line;
      token = NextToken(rest);
    }
  }
  uint64_t vertices = 0, faces = 0;
  if (!ParseWhole(token, vertices) || !ParseWhole(NextToken(rest), faces))
    throw InputError(where + " has no vertex and face counts where they belong: '" + Shown(*line) +
                     "'");
  PolygonSoup soup;
  for (uint64_t i = 0; i < vertices; ++i) {  // grown line by line: the counts are not trusted
    line = lines.Next();
    if (!line)
      throw InputError(where + " ends after " + std::to_string(i) + " of its " +
                       std::to_string(vertices) + " vertices");
    rest = *line;
    double v[4] = {0, 0, 0, 1};
    for (int k = 0; k < (homogeneous ? 4 : 3); ++k)
      if (!ParseWhole(NextToken(rest), v[k]))
        throw InputError(where + " has a vertex line that is no " +
                         std::to_string(homogeneous ? 4 : 3) + " numbers: '" + Shown(*line) + "'");
    soup.positions.push_back({static_cast<float>(v[0] / v[3]), static_cast<float>(v[1] / v[3]),
                              static_cast<float>(v[2] / v[3])});
  }
  for (uint64_t i = 0; i < faces; ++i) {
    line = lines.Next();
    if (!line)
      throw InputError(where + " ends after " + std::to_string(i) + " of its " +
                       std::to_string(faces) + " faces");
    rest = *line;
    uint64_t n = 0;
    if (!ParseWhole(NextToken(rest), n))
      throw InputError(where + " has a face line without its count: '" + Shown(*line) + "'");
    for (uint64_t k = 0; k < n; ++k) {
      uint32_t index = 0;
      if (!ParseWhole(NextToken(rest), index))
        throw InputError(where + " has a face line without its " + std::to_string(n) +
                         " vertex indices: '" + Shown(*line) + "'");
      soup.corners.push_back(index);
    }
    soup.polygon_ends.push_back(soup.corners.size());
  }
  return soup;
}

}  // namespace stablegrasp::datasets
