#include "engine/volume/plus_config.h"

#include <cctype>
#include <cmath>
#include <cstring>
#include <memory>
#include <sstream>
#include <vector>

#include "engine/core/error.h"
#include "engine/core/file_util.h"

namespace skinmap {
namespace {

// Just enough XML for PLUS configs: elements, attributes, comments, declarations.
// No entities beyond the five predefined ones, no DTDs.
struct XmlElement {
  std::string name;
  int line = 0;
  std::vector<std::pair<std::string, std::string>> attributes;
  std::vector<std::unique_ptr<XmlElement>> children;

  const std::string* attribute(const std::string& key) const {
    for (const auto& [k, v] : attributes)
      if (k == key) return &v;
    return nullptr;
  }
  const XmlElement* child(const std::string& child_name) const {
    for (const auto& c : children)
      if (c->name == child_name) return c.get();
    return nullptr;
  }
};

class XmlParser {
 public:
  XmlParser(const std::string& text, std::string where) : s_(text), where_(std::move(where)) {}

  std::unique_ptr<XmlElement> parse_document() {
    std::unique_ptr<XmlElement> root;
    for (;;) {
      skip_space();
      if (pos_ >= s_.size()) break;
      if (starts("<?")) {
        skip_past("?>");
      } else if (starts("<!--")) {
        skip_past("-->");
      } else if (starts("<!")) {
        fail("DOCTYPE and other declarations are not supported");
      } else if (s_[pos_] == '<') {
        if (root) fail("more than one root element");
        root = parse_element();
      } else {
        fail("text outside the root element");
      }
    }
    if (!root) fail("no root element");
    return root;
  }

 private:
  [[noreturn]] void fail(const std::string& why) const {
    throw Error(ErrorKind::kInvalidData, "read PLUS config", where_ + ":" + std::to_string(line_), why);
  }
  bool starts(const char* t) const { return s_.compare(pos_, std::strlen(t), t) == 0; }
  void advance(std::size_t n) {
    for (std::size_t i = 0; i < n && pos_ < s_.size(); ++i, ++pos_)
      if (s_[pos_] == '\n') ++line_;
  }
  void skip_space() {
    while (pos_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[pos_]))) advance(1);
  }
  void skip_past(const char* end) {
    const std::size_t at = s_.find(end, pos_);
    if (at == std::string::npos) fail(std::string("unterminated markup, no '") + end + "'");
    advance(at + std::strlen(end) - pos_);
  }
  std::string name() {
    const std::size_t start = pos_;
    while (pos_ < s_.size() && (std::isalnum(static_cast<unsigned char>(s_[pos_])) || s_[pos_] == '_' ||
                                s_[pos_] == '-' || s_[pos_] == '.' || s_[pos_] == ':'))
      advance(1);
    if (pos_ == start) fail("expected a name");
    return s_.substr(start, pos_ - start);
  }
  std::string unescape(const std::string& raw) {
    std::string out;
    for (std::size_t i = 0; i < raw.size(); ++i) {
      if (raw[i] != '&') {
        out += raw[i];
        continue;
      }
      const std::size_t semi = raw.find(';', i);
      if (semi == std::string::npos) fail("unterminated entity in attribute");
      const std::string e = raw.substr(i + 1, semi - i - 1);
      if (e == "lt") out += '<';
      else if (e == "gt") out += '>';
      else if (e == "amp") out += '&';
      else if (e == "quot") out += '"';
      else if (e == "apos") out += '\'';
      else fail("unsupported entity &" + e + ";");
      i = semi;
    }
    return out;
  }
  std::unique_ptr<XmlElement> parse_element() {
    auto e = std::make_unique<XmlElement>();
    e->line = line_;
    advance(1);  // '<'
    e->name = name();
    for (;;) {
      skip_space();
      if (pos_ >= s_.size()) fail("unterminated element <" + e->name + ">");
      if (starts("/>")) {
        advance(2);
        return e;
      }
      if (s_[pos_] == '>') {
        advance(1);
        break;
      }
      const std::string key = name();
      skip_space();
      if (pos_ >= s_.size() || s_[pos_] != '=') fail("attribute " + key + " of <" + e->name + "> has no value");
      advance(1);
      skip_space();
      if (pos_ >= s_.size() || (s_[pos_] != '"' && s_[pos_] != '\''))
        fail("attribute " + key + " of <" + e->name + "> must be quoted");
      const char quote = s_[pos_];
      advance(1);
      const std::size_t end = s_.find(quote, pos_);
      if (end == std::string::npos) fail("unterminated value of attribute " + key);
      const std::string raw = s_.substr(pos_, end - pos_);
      advance(end + 1 - pos_);
      for (const auto& [k, v] : e->attributes)
        if (k == key) fail("attribute " + key + " repeated in <" + e->name + ">");
      e->attributes.emplace_back(key, unescape(raw));
    }
    for (;;) {
      const std::size_t lt = s_.find('<', pos_);
      if (lt == std::string::npos) fail("element <" + e->name + "> is not closed");
      advance(lt - pos_);
      if (starts("<!--")) {
        skip_past("-->");
      } else if (starts("</")) {
        advance(2);
        const std::string closing = name();
        if (closing != e->name) fail("</" + closing + "> closes <" + e->name + ">");
        skip_space();
        if (pos_ >= s_.size() || s_[pos_] != '>') fail("malformed closing tag </" + closing);
        advance(1);
        return e;
      } else if (starts("<?")) {
        skip_past("?>");
      } else {
        e->children.push_back(parse_element());
      }
    }
  }

  const std::string& s_;
  std::string where_;
  std::size_t pos_ = 0;
  int line_ = 1;
};

std::vector<double> numbers(const XmlElement& e, const std::string& key, const std::string& where, std::size_t count) {
  const std::string* text = e.attribute(key);
  std::vector<double> v;
  if (text == nullptr) return v;
  std::istringstream in(*text);
  double x;
  while (in >> x) v.push_back(x);
  if (!in.eof() || v.size() != count || [&] {
        for (double d : v)
          if (!std::isfinite(d)) return true;
        return false;
      }())
    throw Error(ErrorKind::kInvalidData, "read PLUS config",
                where + ":" + std::to_string(e.line) + ": <" + e.name + "> " + key,
                "expected " + std::to_string(count) + " numbers, got \"" + *text + "\"");
  return v;
}

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

void find_all(const XmlElement& e, const std::string& name, std::vector<const XmlElement*>& out) {
  if (e.name == name) out.push_back(&e);
  for (const auto& c : e.children) find_all(*c, name, out);
}

}  // namespace

PlusReconstructionConfig parse_plus_config(const std::string& xml, const std::string& where) {
  XmlParser parser(xml, where);
  const std::unique_ptr<XmlElement> root = parser.parse_document();
  auto bad = [&](const XmlElement& e, const std::string& key, const std::string& why) {
    return Error(ErrorKind::kInvalidData, "read PLUS config",
                 where + ":" + std::to_string(e.line) + ": <" + e.name + ">" + (key.empty() ? "" : " " + key), why);
  };
  PlusReconstructionConfig config;

  std::vector<const XmlElement*> transforms;
  find_all(*root, "Transform", transforms);
  bool have_calibration = false;
  for (const XmlElement* t : transforms) {
    const std::string* from = t->attribute("From");
    const std::string* to = t->attribute("To");
    if (from == nullptr || to == nullptr || *from != "Image" || *to != "Probe") continue;
    const std::vector<double> m = numbers(*t, "Matrix", where, 16);
    if (m.empty()) throw bad(*t, "Matrix", "the Image -> Probe transform has no Matrix");
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) config.image_to_probe(r, c) = m[static_cast<std::size_t>(r * 4 + c)];
    have_calibration = true;
  }
  if (!have_calibration)
    throw Error(ErrorKind::kInvalidData, "read PLUS config", where + ": CoordinateDefinitions",
                "no <Transform From=\"Image\" To=\"Probe\" Matrix=...> (the probe calibration)");

  std::vector<const XmlElement*> recon;
  find_all(*root, "VolumeReconstruction", recon);
  if (recon.empty())
    throw Error(ErrorKind::kInvalidData, "read PLUS config", where, "no <VolumeReconstruction> element");
  const XmlElement& vr = *recon.front();
  ReconstructionOptions& o = config.options;

  if (const auto sp = numbers(vr, "OutputSpacing", where, 3); !sp.empty()) {
    if (std::fabs(sp[0] - sp[1]) > 1e-9 || std::fabs(sp[0] - sp[2]) > 1e-9)
      throw bad(vr, "OutputSpacing", "only isotropic spacing is supported");
    if (!(sp[0] > 0)) throw bad(vr, "OutputSpacing", "must be positive");
    o.spacing_mm = sp[0];
  }
  if (const std::string* s = vr.attribute("Interpolation")) {
    const std::string v = upper(*s);
    if (v == "NEAREST_NEIGHBOR") o.interpolation = Interpolation::kNearestNeighbor;
    else if (v == "LINEAR") o.interpolation = Interpolation::kLinear;
    else throw bad(vr, "Interpolation", "expected NEAREST_NEIGHBOR or LINEAR, got \"" + *s + "\"");
  }
  if (const std::string* s = vr.attribute("CompoundingMode")) {
    const std::string v = upper(*s);
    if (v == "MEAN") o.compounding = Compounding::kMean;
    else if (v == "MAXIMUM") o.compounding = Compounding::kMaximum;
    else if (v == "LATEST") o.compounding = Compounding::kLatest;
    else if (v == "IMPORTANCE_MASK") throw bad(vr, "CompoundingMode", "IMPORTANCE_MASK is not supported");
    else throw bad(vr, "CompoundingMode", "expected MEAN, MAXIMUM or LATEST, got \"" + *s + "\"");
  } else if (const std::string* c = vr.attribute("Compounding")) {
    // Older configs: Compounding="On" averaged; "Off" let later frames overwrite.
    const std::string v = upper(*c);
    if (v == "ON") o.compounding = Compounding::kMean;
    else if (v == "OFF") o.compounding = Compounding::kLatest;
    else throw bad(vr, "Compounding", "expected On or Off");
  }
  if (const auto org = numbers(vr, "ClipRectangleOrigin", where, 2); !org.empty()) {
    o.clip.x = static_cast<int>(org[0]);
    o.clip.y = static_cast<int>(org[1]);
  }
  if (const auto size = numbers(vr, "ClipRectangleSize", where, 2); !size.empty()) {
    o.clip.width = static_cast<int>(size[0]);
    o.clip.height = static_cast<int>(size[1]);
  }
  if (o.clip.x < 0 || o.clip.y < 0 || o.clip.width < 0 || o.clip.height < 0)
    throw bad(vr, "ClipRectangleOrigin", "the clip rectangle must not be negative");
  if (const auto angles = numbers(vr, "FanAnglesDeg", where, 2); !angles.empty()) {
    o.fan.enabled = true;
    o.fan.angle_left_deg = angles[0];
    o.fan.angle_right_deg = angles[1];
    if (const auto fo = numbers(vr, "FanOriginPixel", where, 2); !fo.empty()) {
      o.fan.origin_x = fo[0];
      o.fan.origin_y = fo[1];
    }
    if (const auto r = numbers(vr, "FanRadiusStartPixel", where, 1); !r.empty()) o.fan.radius_start = r[0];
    if (const auto r = numbers(vr, "FanRadiusStopPixel", where, 1); !r.empty()) o.fan.radius_stop = r[0];
  }
  const std::string* fill = vr.attribute("FillHoles");
  if (fill != nullptr && upper(*fill) == "ON") {
    const XmlElement* hf = vr.child("HoleFilling");
    const XmlElement* el = hf ? hf->child("HoleFillingElement") : nullptr;
    if (el == nullptr) throw bad(vr, "FillHoles", "FillHoles is ON but there is no <HoleFilling><HoleFillingElement>");
    const std::string* type = el->attribute("Type");
    const std::string t = type ? upper(*type) : "";
    if (t == "STICK") {
      o.fill.method = HoleFillMethod::kStick;
      if (const auto v = numbers(*el, "StickLengthLimit", where, 1); !v.empty()) o.fill.stick_length = static_cast<int>(v[0]);
      if (const auto v = numbers(*el, "NumberOfSticksToUse", where, 1); !v.empty()) o.fill.sticks_to_use = static_cast<int>(v[0]);
    } else if (t == "NEAREST_NEIGHBOR" || t == "GAUSSIAN" || t == "GAUSSIAN_ACCUMULATION" ||
               t == "DISTANCE_WEIGHT_INVERSE") {
      // Our box average stands in for IGSIO's weighted kernels (same support rule).
      o.fill.method = HoleFillMethod::kBoxAverage;
      if (const auto v = numbers(*el, "Size", where, 1); !v.empty()) o.fill.kernel_size = static_cast<int>(v[0]);
      if (const auto v = numbers(*el, "MinimumKnownVoxelsRatio", where, 1); !v.empty()) o.fill.min_support = v[0];
    } else {
      throw bad(*el, "Type", "expected STICK, NEAREST_NEIGHBOR, GAUSSIAN or DISTANCE_WEIGHT_INVERSE");
    }
  } else if (fill != nullptr && upper(*fill) != "OFF") {
    throw bad(vr, "FillHoles", "expected ON or OFF");
  }
  const auto origin = numbers(vr, "OutputOrigin", where, 3);
  const auto extent = numbers(vr, "OutputExtent", where, 6);
  if (!origin.empty() && !extent.empty()) {
    VolumeGrid g;
    g.spacing = Eigen::Vector3d::Constant(o.spacing_mm > 0 ? o.spacing_mm : 1.0);
    for (int a = 0; a < 3; ++a) {
      const int lo = static_cast<int>(extent[static_cast<std::size_t>(2 * a)]);
      const int hi = static_cast<int>(extent[static_cast<std::size_t>(2 * a + 1)]);
      if (hi < lo) throw bad(vr, "OutputExtent", "max below min");
      g.dims[a] = hi - lo + 1;
      g.origin[a] = origin[static_cast<std::size_t>(a)] + lo * g.spacing[a];
    }
    config.grid = g;
  }
  if (const std::string why = o.check(); !why.empty()) throw bad(vr, "", why);
  return config;
}

PlusReconstructionConfig read_plus_config(const std::filesystem::path& path) {
  return parse_plus_config(read_file_limited(path, std::uint64_t{16} << 20), path.string());
}

}  // namespace skinmap
